<?xml version="1.0" ?>
<State openmmVersion="8.6.1" stepCount="3" time="3e+10" type="State" version="1">
	<PeriodicBoxVectors>
		<A x="2" y="0" z="0"/>
		<B x="0" y="2" z="0"/>
		<C x="0" y="0" z="2"/>
	</PeriodicBoxVectors>
	<Parameters/>
	<Positions>
		<Position x="-469.6487468630987" y="0" z="3143.825204309024"/>
		<Position x="470.17784992843593" y="0" z="2799.2574055942428"/>
		<Position x="2116.564205392226" y="0" z="3291.6495780196005"/>
		<Position x="2884.849682648316" y="0" z="2649.9811079608094"/>
	</Positions>
	<IntegratorParameters version="1">
		<GlobalVariables HSHAKE_python_class_lost__call_openmm_hshake_restore_integrator="1e+308" hshake_energy_tolerance="-1" hshake_max_iterations="1000" hshake_mobility_model="3" hshake_pair_cutoff="2.5" hshake_platform="0" hshake_radius="500" hshake_runtime_count="0" hshake_runtime_version="0" hshake_scheme="0" hshake_solver="0" hshake_step_halving="0" hshake_stresslets="0" hshake_viscosity="602.2140760000001" hshake_wall_z="0"/>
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
