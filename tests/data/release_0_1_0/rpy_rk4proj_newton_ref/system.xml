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
		<Particle mass="1"/>
		<Particle mass="1"/>
		<Particle mass="1"/>
		<Particle mass="1"/>
		<Particle mass="1"/>
	</Particles>
	<Constraints>
		<Constraint d="1000.9999999999999" p1="0" p2="1"/>
		<Constraint d="1000.9999999999999" p1="1" p2="2"/>
		<Constraint d="1000.9999999999999" p1="2" p2="3"/>
		<Constraint d="1100" p1="4" p2="5"/>
		<Constraint d="1100" p1="5" p2="6"/>
		<Constraint d="1100" p1="6" p2="7"/>
		<Constraint d="1100" p1="7" p2="8"/>
	</Constraints>
	<Forces>
		<Force energy="0" forceGroup="31" name="HSHAKEAngleConstraints" type="CustomAngleForce" usesPeriodic="0" version="3">
			<PerAngleParameters>
				<Parameter name="hshake_target"/>
			</PerAngleParameters>
			<GlobalParameters>
				<Parameter default="1" name="hshake_angle_constraint_carrier"/>
			</GlobalParameters>
			<EnergyParameterDerivatives/>
			<Angles>
				<Angle p1="0" p2="1" p3="2" param1="1.0471975511965976"/>
				<Angle p1="1" p2="2" p3="3" param1="2.0943951023931953"/>
			</Angles>
		</Force>
		<Force energy="0" forceGroup="31" name="HSHAKETorsionConstraints" type="CustomTorsionForce" usesPeriodic="0" version="3">
			<PerTorsionParameters>
				<Parameter name="hshake_target"/>
			</PerTorsionParameters>
			<GlobalParameters>
				<Parameter default="1" name="hshake_torsion_constraint_carrier"/>
			</GlobalParameters>
			<EnergyParameterDerivatives/>
			<Torsions>
				<Torsion p1="0" p2="1" p3="2" p4="3" param1="0"/>
			</Torsions>
		</Force>
		<Force energy="-(fx*x + fy*y + fz*z)" forceGroup="0" name="HSHAKEGravity" type="CustomExternalForce" version="1">
			<PerParticleParameters>
				<Parameter name="fx"/>
				<Parameter name="fy"/>
				<Parameter name="fz"/>
			</PerParticleParameters>
			<GlobalParameters/>
			<Particles>
				<Particle index="0" param1=".0008879455077898639" param2="0" param3="-.002959818359299546"/>
				<Particle index="1" param1=".0008879455077898639" param2="0" param3="-.002959818359299546"/>
				<Particle index="2" param1=".0008879455077898639" param2="0" param3="-.002959818359299546"/>
				<Particle index="3" param1=".0008879455077898639" param2="0" param3="-.002959818359299546"/>
				<Particle index="4" param1=".0008879455077898639" param2="0" param3="-.002959818359299546"/>
				<Particle index="5" param1=".0008879455077898639" param2="0" param3="-.002959818359299546"/>
				<Particle index="6" param1=".0008879455077898639" param2="0" param3="-.002959818359299546"/>
				<Particle index="7" param1=".0008879455077898639" param2="0" param3="-.002959818359299546"/>
				<Particle index="8" param1=".0008879455077898639" param2="0" param3="-.002959818359299546"/>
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
				<Particle index="4" param1="500" param2="100" param3="25" param4="50"/>
				<Particle index="5" param1="500" param2="100" param3="25" param4="50"/>
				<Particle index="6" param1="500" param2="100" param3="25" param4="50"/>
				<Particle index="7" param1="500" param2="100" param3="25" param4="50"/>
				<Particle index="8" param1="500" param2="100" param3="25" param4="50"/>
			</Particles>
		</Force>
	</Forces>
</System>
