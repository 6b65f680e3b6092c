<?xml version="1.0" ?>
<State openmmVersion="8.6.1" stepCount="3" time="3e+10" type="State" version="1">
	<PeriodicBoxVectors>
		<A x="2" y="0" z="0"/>
		<B x="0" y="2" z="0"/>
		<C x="0" y="0" z="2"/>
	</PeriodicBoxVectors>
	<Parameters/>
	<Positions>
		<Position x=".25643861951300734" y="-1.0947344861431387" z="2970.368257730249"/>
		<Position x="1200.2560496587625" y="-.5464610728660515" z="2969.5727064031366"/>
		<Position x=".8249307824533963" y="1298.2692188816297" z="3472.539125684667"/>
		<Position x="2600.190667249692" y="199.85428034939162" z="2974.327122611969"/>
	</Positions>
	<IntegratorParameters version="1">
		<GlobalVariables HSHAKE_python_class_lost__call_openmm_hshake_restore_integrator="1e+308" hshake_energy_tolerance="-1" hshake_max_iterations="1000" hshake_mobility_model="1" hshake_pair_cutoff="0" hshake_platform="0" hshake_radius="500" hshake_runtime_count="2" hshake_runtime_version="1" hshake_scheme="0" hshake_solver="0" hshake_step_halving="0" hshake_stresslets="0" hshake_viscosity="602.2140760000001" hshake_wall_z="0"/>
		<PerDofVariables>
			<hshake_positions>
				<Value x="0" y="0" z="0"/>
				<Value x="0" y="0" z="0"/>
				<Value x="0" y="0" z="0"/>
				<Value x="0" y="0" z="0"/>
			</hshake_positions>
			<hshake_runtime_0>
				<Value x="0" y="0" z="1"/>
				<Value x="-1" y="-1" z="1200"/>
				<Value x="0" y="1" z="3"/>
				<Value x="-1" y="-1" z="1414.213562373095"/>
			</hshake_runtime_0>
			<hshake_runtime_1>
				<Value x="0" y="0" z="0"/>
				<Value x="0" y="0" z="0"/>
				<Value x="0" y="0" z="0"/>
				<Value x="0" y="0" z="0"/>
			</hshake_runtime_1>
			<hshake_runtime_2>
				<Value x="0" y="0" z="0"/>
				<Value x="0" y="0" z="0"/>
				<Value x="0" y="0" z="0"/>
				<Value x="0" y="0" z="0"/>
			</hshake_runtime_2>
			<hshake_runtime_3>
				<Value x="0" y="0" z="0"/>
				<Value x="0" y="0" z="0"/>
				<Value x="0" y="0" z="0"/>
				<Value x="0" y="0" z="0"/>
			</hshake_runtime_3>
			<hshake_runtime_4>
				<Value x="0" y="0" z="0"/>
				<Value x="0" y="0" z="0"/>
				<Value x="0" y="0" z="0"/>
				<Value x="0" y="0" z="0"/>
			</hshake_runtime_4>
			<hshake_runtime_5>
				<Value x="0" y="0" z="0"/>
				<Value x="0" y="0" z="0"/>
				<Value x="0" y="0" z="0"/>
				<Value x="0" y="0" z="0"/>
			</hshake_runtime_5>
			<hshake_runtime_6>
				<Value x="0" y="0" z="0"/>
				<Value x="0" y="0" z="0"/>
				<Value x="0" y="0" z="0"/>
				<Value x="0" y="0" z="0"/>
			</hshake_runtime_6>
			<hshake_runtime_7>
				<Value x="0" y="0" z="0"/>
				<Value x="0" y="0" z="0"/>
				<Value x="0" y="0" z="0"/>
				<Value x="0" y="0" z="0"/>
			</hshake_runtime_7>
			<hshake_runtime_8>
				<Value x="0" y="0" z="0"/>
				<Value x="0" y="0" z="0"/>
				<Value x="0" y="0" z="0"/>
				<Value x="0" y="0" z="0"/>
			</hshake_runtime_8>
			<hshake_runtime_9>
				<Value x="0" y="0" z="0"/>
				<Value x="0" y="0" z="0"/>
				<Value x="0" y="0" z="0"/>
				<Value x="0" y="0" z="0"/>
			</hshake_runtime_9>
			<hshake_runtime_10>
				<Value x="0" y="0" z="0"/>
				<Value x="0" y="0" z="0"/>
				<Value x="0" y="0" z="0"/>
				<Value x="0" y="0" z="0"/>
			</hshake_runtime_10>
			<hshake_runtime_11>
				<Value x="0" y="0" z="0"/>
				<Value x="0" y="0" z="0"/>
				<Value x="0" y="0" z="0"/>
				<Value x="0" y="0" z="0"/>
			</hshake_runtime_11>
		</PerDofVariables>
	</IntegratorParameters>
</State>
