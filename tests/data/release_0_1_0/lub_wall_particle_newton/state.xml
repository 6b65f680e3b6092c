<?xml version="1.0" ?>
<State openmmVersion="8.6.1" stepCount="3" time="3e+10" type="State" version="1">
	<PeriodicBoxVectors>
		<A x="2" y="0" z="0"/>
		<B x="0" y="2" z="0"/>
		<C x="0" y="0" z="2"/>
	</PeriodicBoxVectors>
	<Parameters/>
	<Positions>
		<Position x="-470.8372856561603" y="0" z="1758.2264139858946"/>
		<Position x="469.942959234241" y="0" z="1416.2709624103516"/>
		<Position x="2117.8900498955168" y="0" z="1907.4116993335056"/>
		<Position x="2886.447416810483" y="0" z="1266.0689097274912"/>
	</Positions>
	<IntegratorParameters version="1">
		<GlobalVariables HSHAKE_python_class_lost__call_openmm_hshake_restore_integrator="1e+308" hshake_energy_tolerance="-1" hshake_max_iterations="1000" hshake_mobility_model="4" hshake_pair_cutoff="3" hshake_platform="0" hshake_radius="500" hshake_runtime_count="0" hshake_runtime_version="0" hshake_scheme="0" hshake_solver="6" hshake_step_halving="0" hshake_stresslets="1" hshake_viscosity="602.2140760000001" hshake_wall_z="0"/>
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
