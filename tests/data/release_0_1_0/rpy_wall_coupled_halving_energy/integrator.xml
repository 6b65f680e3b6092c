<?xml version="1.0" ?>
<Integrator constraintTolerance="1e-09" integrationForceGroups="-1" kineticEnergyExpression="0" randomSeed="0" stepSize="1e+10" type="CustomIntegrator" version="3">
	<GlobalVariables>
		<Variable name="HSHAKE_python_class_lost__call_openmm_hshake_restore_integrator" value="1e+308"/>
		<Variable name="hshake_mobility_model" value="2"/>
		<Variable name="hshake_radius" value="500"/>
		<Variable name="hshake_viscosity" value="602.2140760000001"/>
		<Variable name="hshake_wall_z" value="0"/>
		<Variable name="hshake_pair_cutoff" value="0"/>
		<Variable name="hshake_stresslets" value="0"/>
		<Variable name="hshake_scheme" value="0"/>
		<Variable name="hshake_solver" value="2"/>
		<Variable name="hshake_max_iterations" value="1000"/>
		<Variable name="hshake_platform" value="0"/>
		<Variable name="hshake_step_halving" value="3"/>
		<Variable name="hshake_energy_tolerance" value=".001"/>
		<Variable name="hshake_runtime_count" value="0"/>
		<Variable name="hshake_runtime_version" value="0"/>
	</GlobalVariables>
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
	<Computations>
		<Computation computationExpression="x + HSHAKE_python_class_lost__call_openmm_hshake_restore_integrator*HSHAKE_python_class_lost__call_openmm_hshake_restore_integrator - HSHAKE_python_class_lost__call_openmm_hshake_restore_integrator*HSHAKE_python_class_lost__call_openmm_hshake_restore_integrator" computationType="1" computationVariable="x"/>
	</Computations>
	<Functions/>
</Integrator>
