<?xml version="1.0" ?>
<System openmmVersion="8.6.1" type="System" version="1">
	<PeriodicBoxVectors>
		<A x="2" y="0" z="0"/>
		<B x="0" y="2" z="0"/>
		<C x="0" y="0" z="2"/>
	</PeriodicBoxVectors>
	<Particles>
		<Particle mass="1"/>
		<Particle mass="1"/>
		<Particle mass="1"/>
		<Particle mass="1"/>
	</Particles>
	<Constraints>
		<Constraint d="1000.9999999999999" p1="0" p2="1"/>
		<Constraint d="1000.9999999999999" p1="2" p2="3"/>
	</Constraints>
	<Forces>
		<Force energy="-(fx*x + fy*y + fz*z)" forceGroup="0" name="HSHAKEGravity" type="CustomExternalForce" version="1">
			<PerParticleParameters>
				<Parameter name="fx"/>
				<Parameter name="fy"/>
				<Parameter name="fz"/>
			</PerParticleParameters>
			<GlobalParameters/>
			<Particles>
				<Particle index="0" param1="0" param2="0" param3="-.0030901410881788"/>
				<Particle index="1" param1="0" param2="0" param3="-.0030901410881788"/>
				<Particle index="2" param1="0" param2="0" param3="-.0030901410881788"/>
				<Particle index="3" param1="0" param2="0" param3="-.0030901410881788"/>
			</Particles>
		</Force>
		<Force energy="select(step(s - rho), 0, select(step(s - sc), ewall, ec + fc*(sc - s)));ewall = eps*((rho/s)^12 - 2*(rho/s)^6 + 1);ec = eps*((rho/sc)^12 - 2*(rho/sc)^6 + 1);fc = 12*eps/rho*((rho/sc)^13 - (rho/sc)^7);s = z - z0" forceGroup="0" name="HSHAKEWallRepulsion" type="CustomExternalForce" version="1">
			<PerParticleParameters>
				<Parameter name="z0"/>
				<Parameter name="rho"/>
				<Parameter name="eps"/>
				<Parameter name="sc"/>
			</PerParticleParameters>
			<GlobalParameters/>
			<Particles>
				<Particle index="0" param1="500" param2="100" param3="25" param4="50"/>
				<Particle index="1" param1="500" param2="100" param3="25" param4="50"/>
				<Particle index="2" param1="500" param2="100" param3="25" param4="50"/>
				<Particle index="3" param1="500" param2="100" param3="25" param4="50"/>
			</Particles>
		</Force>
	</Forces>
</System>
