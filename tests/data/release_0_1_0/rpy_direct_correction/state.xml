<?xml version="1.0" ?>
<State openmmVersion="8.6.1" stepCount="3" time="3e+10" type="State" version="1">
	<PeriodicBoxVectors>
		<A x="2" y="0" z="0"/>
		<B x="0" y="2" z="0"/>
		<C x="0" y="0" z="2"/>
	</PeriodicBoxVectors>
	<Parameters/>
	<Positions>
		<Position x="-469.1928745379397" y="0" z="3143.0436748277443"/>
		<Position x="470.5978460727153" y="0" z="2798.3780351127502"/>
		<Position x="2117.0684127765344" y="0" z="3290.6167950755726"/>
		<Position x="2885.3908542762983" y="0" z="2648.992584348532"/>
	</Positions>
	<IntegratorParameters version="1">
		<GlobalVariables HSHAKE_python_class_lost__call_openmm_hshake_restore_integrator="1e+308" hshake_energy_tolerance="-1" hshake_max_iterations="1000" hshake_mobility_model="1" hshake_pair_cutoff="0" hshake_platform="0" hshake_radius="500" hshake_runtime_count="0" hshake_runtime_version="0" hshake_scheme="0" hshake_solver="5" hshake_step_halving="0" hshake_stresslets="0" hshake_viscosity="602.2140760000001" hshake_wall_z="0"/>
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
