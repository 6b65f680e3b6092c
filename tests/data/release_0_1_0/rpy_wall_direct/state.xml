<?xml version="1.0" ?>
<State openmmVersion="8.6.1" stepCount="3" time="3e+10" type="State" version="1">
	<PeriodicBoxVectors>
		<A x="2" y="0" z="0"/>
		<B x="0" y="2" z="0"/>
		<C x="0" y="0" z="2"/>
	</PeriodicBoxVectors>
	<Parameters/>
	<Positions>
		<Position x="-470.22906813384463" y="0" z="3153.0572019710494"/>
		<Position x="470.0255984736307" y="0" z="2809.6592376164745"/>
		<Position x="2117.6693692925774" y="0" z="3301.1201905887024"/>
		<Position x="2886.3274023037548" y="0" z="2659.8980541278756"/>
	</Positions>
	<IntegratorParameters version="1">
		<GlobalVariables HSHAKE_python_class_lost__call_openmm_hshake_restore_integrator="1e+308" hshake_energy_tolerance="-1" hshake_max_iterations="1000" hshake_mobility_model="2" hshake_pair_cutoff="0" hshake_platform="0" hshake_radius="500" hshake_runtime_count="0" hshake_runtime_version="0" hshake_scheme="1" hshake_solver="4" hshake_step_halving="0" hshake_stresslets="0" hshake_viscosity="602.2140760000001" hshake_wall_z="0"/>
		<PerDofVariables>
			<hshake_positions>
				<Value x="0" y="0" z="0"/>
				<Value x="0" y="0" z="0"/>
				<Value x="0" y="0" z="0"/>
				<Value x="0" y="0" z="0"/>
			</hshake_positions>
		</PerDofVariables>
	</IntegratorParameters>
</State>
