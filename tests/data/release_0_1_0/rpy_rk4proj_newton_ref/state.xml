<?xml version="1.0" ?>
<State openmmVersion="8.6.1" stepCount="3" time="1.5e+10" type="State" version="1">
	<PeriodicBoxVectors>
		<A x="2" y="0" z="0"/>
		<B x="0" y="2" z="0"/>
		<C x="0" y="0" z="2"/>
	</PeriodicBoxVectors>
	<Parameters hshake_angle_constraint_carrier="1" hshake_torsion_constraint_carrier="1"/>
	<Positions>
		<Position x="-376.13482171721074" y="-.12012174246979988" z="4299.172064022519"/>
		<Position x="-551.0047032533794" y="-.08489582225364244" z="3313.564878937781"/>
		<Position x="389.9910939418859" y="-.18664316702293682" z="3654.926709417295"/>
		<Position x="564.8609754780545" y="-.22186908723909424" z="4640.533894502033"/>
		<Position x="4406.19196949506" y="1237.165329461371" z="4411.708776699629"/>
		<Position x="5087.120875172117" y="384.47898125503065" z="4550.4957249187655"/>
		<Position x="4263.241439534051" y="-272.802169163178" z="4235.528798341356"/>
		<Position x="3258.091303065366" y="-388.71581810904433" z="3803.976681969489"/>
		<Position x="3015.561633323814" y="-963.8806807712332" z="2898.2367965421995"/>
	</Positions>
	<IntegratorParameters version="1">
		<GlobalVariables HSHAKE_python_class_lost__call_openmm_hshake_restore_integrator="1e+308" hshake_energy_tolerance="-1" hshake_max_iterations="1000" hshake_mobility_model="1" hshake_pair_cutoff="0" hshake_platform="1" hshake_radius="500" hshake_runtime_count="0" hshake_runtime_version="0" hshake_scheme="2" hshake_solver="3" hshake_step_halving="0" hshake_stresslets="0" hshake_viscosity="602.2140760000001" hshake_wall_z="0"/>
		<PerDofVariables>
			<hshake_positions>
				<Value x="0" y="0" z="0"/>
				<Value x="0" y="0" z="0"/>
				<Value x="0" y="0" z="0"/>
				<Value x="0" y="0" z="0"/>
				<Value x="0" y="0" z="0"/>
				<Value x="0" y="0" z="0"/>
				<Value x="0" y="0" z="0"/>
				<Value x="0" y="0" z="0"/>
				<Value x="0" y="0" z="0"/>
			</hshake_positions>
		</PerDofVariables>
	</IntegratorParameters>
</State>
