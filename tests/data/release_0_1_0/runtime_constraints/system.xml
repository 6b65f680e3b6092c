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
	<Constraints/>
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
	</Forces>
</System>
