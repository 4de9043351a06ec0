<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="2.0" modelName="pd_controller"
    guid="{6f1d2c3e-8a4b-4c5d-9e6f-0a1b2c3d4e5f}" generationTool="gcc"
    description="the packaged PD pitch controller of blade_rig_sim, in C">
  <CoSimulation modelIdentifier="pd_controller" canHandleVariableCommunicationStepSize="true"/>
  <UnitDefinitions>
    <Unit name="s"/><Unit name="rad"/><Unit name="rad/s"/>
  </UnitDefinitions>
  <DefaultExperiment stepSize="0.001"/>
  <ModelVariables>
    <ScalarVariable name="t" valueReference="0" causality="input" variability="continuous"><Real unit="s" start="0"/></ScalarVariable>
    <ScalarVariable name="phi" valueReference="1" causality="input" variability="continuous"><Real unit="rad" start="0"/></ScalarVariable>
    <ScalarVariable name="phi_dot" valueReference="2" causality="input" variability="continuous"><Real unit="rad/s" start="0"/></ScalarVariable>
    <ScalarVariable name="theta_law" valueReference="3" causality="input" variability="continuous"><Real unit="rad" start="0"/></ScalarVariable>
    <ScalarVariable name="theta_cmd" valueReference="4" causality="output" variability="continuous" initial="exact"><Real unit="rad" start="0"/></ScalarVariable>
    <ScalarVariable name="kp" valueReference="5" causality="parameter" variability="fixed"><Real start="0"/></ScalarVariable>
    <ScalarVariable name="kd" valueReference="6" causality="parameter" variability="fixed"><Real unit="s" start="0.0025"/></ScalarVariable>
    <ScalarVariable name="limit_rad" valueReference="7" causality="parameter" variability="fixed"><Real unit="rad" start="0.087266462599716477"/></ScalarVariable>
    <ScalarVariable name="slew_radps" valueReference="8" causality="parameter" variability="fixed"><Real unit="rad/s" start="50"/></ScalarVariable>
    <ScalarVariable name="start_time_s" valueReference="9" causality="parameter" variability="fixed"><Real unit="s" start="0"/></ScalarVariable>
  </ModelVariables>
  <ModelStructure>
    <Outputs><Unknown index="5"/></Outputs>
  </ModelStructure>
</fmiModelDescription>
