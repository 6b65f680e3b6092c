<?xml version="1.0" ?>
<State openmmVersion="8.6.1" stepCount="3" time="3e+10" type="State" version="1">
	<PeriodicBoxVectors>
		<A x="2" y="0" z="0"/>
		<B x="0" y="2" z="0"/>
		<C x="0" y="0" z="2"/>
	</PeriodicBoxVectors>
	<Parameters hshake_angle_constraint_carrier="1" hshake_torsion_constraint_carrier="1"/>
	<Positions>
		<Position x="-372.92532190623854" y="-.1701690748943265" z="4292.671028238274"/>
		<Position x="-548.8759309977968" y="-.08517044900109104" z="3307.2562039466484"/>
		<Position x="392.49363241001396" y="-.27929747751169454" z="3647.5859079124452"/>
		<Position x="568.4442415013813" y="-.36429610336199314" z="4633.000732203768"/>
		<Position x="4410.929044517864" y="1237.6584012615297" z="4409.205460991187"/>
		<Position x="5091.705087335333" y="384.6443823700112" z="4546.722962060432"/>
		<Position x="4268.378879481403" y="-273.163902373415" z="4231.410076209258"/>
		<Position x="3262.9341648600794" y="-389.56639932132873" z="3800.676533814022"/>
		<Position x="3018.9288217910726" y="-966.8360821065314" z="2896.6737097637174"/>
	</Positions>
	<IntegratorParameters version="1">
		<GlobalVariables HSHAKE_python_class_lost__call_openmm_hshake_restore_integrator="1e+308" hshake_energy_tolerance=".001" hshake_max_iterations="1000" hshake_mobility_model="2" hshake_pair_cutoff="0" hshake_platform="0" hshake_radius="500" hshake_runtime_count="0" hshake_runtime_version="0" hshake_scheme="0" hshake_solver="2" hshake_step_halving="3" hshake_stresslets="0" hshake_viscosity="602.2140760000001" hshake_wall_z="0"/>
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
