<?xml version="1.0" ?>
<State openmmVersion="8.6.1" stepCount="3" time="1.5e+10" type="State" version="1">
	<PeriodicBoxVectors>
		<A x="2" y="0" z="0"/>
		<B x="0" y="2" z="0"/>
		<C x="0" y="0" z="2"/>
	</PeriodicBoxVectors>
	<Parameters hshake_angle_constraint_carrier="1" hshake_torsion_constraint_carrier="1"/>
	<Positions>
		<Position x="-381.0585547481439" y="0" z="4313.8929018717645"/>
		<Position x="-554.8803805927411" y="0" z="3328.100341106544"/>
		<Position x="385.75193281395303" y="0" z="3670.4625045755383"/>
		<Position x="559.5737586585502" y="0" z="4656.255065340759"/>
		<Position x="4402.928138188106" y="1237.490661060222" z="4422.067172896515"/>
		<Position x="5083.81055904246" y="384.88098379236374" z="4561.551463053908"/>
		<Position x="4259.276055845404" y="-272.47184940718375" z="4248.453865295461"/>
		<Position x="3253.7120808439895" y="-387.929495492049" z="3817.74442246898"/>
		<Position x="3012.006611244564" y="-961.9702999533529" z="2911.071592403393"/>
	</Positions>
	<IntegratorParameters version="1">
		<GlobalVariables HSHAKE_python_class_lost__call_openmm_hshake_restore_integrator="1e+308" hshake_energy_tolerance="-1" hshake_max_iterations="5000" hshake_mobility_model="0" hshake_pair_cutoff="0" hshake_platform="2" hshake_radius="500" hshake_runtime_count="0" hshake_runtime_version="0" hshake_scheme="1" hshake_solver="1" hshake_step_halving="0" hshake_stresslets="0" hshake_viscosity="602.2140760000001" hshake_wall_z="0"/>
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
