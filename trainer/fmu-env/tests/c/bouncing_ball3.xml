<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="3.0" modelName="BouncingBall" instantiationToken="{fmu-env-bouncing-ball}" generationTool="fmu-env tests">
  <ModelExchange modelIdentifier="bouncing_ball3"/>
  <DefaultExperiment startTime="0" stopTime="3" stepSize="0.01"/>
  <ModelVariables>
    <Float64 name="h" valueReference="0" causality="output" variability="continuous" initial="exact" start="1"/>
    <Float64 name="v" valueReference="1" causality="output" variability="continuous" initial="exact" start="0"/>
    <Float64 name="der(h)" valueReference="2" causality="local" variability="continuous" derivative="0"/>
    <Float64 name="der(v)" valueReference="3" causality="local" variability="continuous" derivative="1"/>
    <Float64 name="g" valueReference="4" causality="parameter" variability="fixed" start="9.81"/>
    <Float64 name="e" valueReference="5" causality="parameter" variability="tunable" start="0.7"/>
    <Float64 name="v_min" valueReference="6" causality="parameter" variability="fixed" start="0.1"/>
    <Float64 name="u" valueReference="7" causality="input" variability="continuous" start="0" min="-1" max="1"/>
    <Float64 name="reward" valueReference="8" causality="output" variability="continuous" initial="calculated"/>
    <UInt64 name="seed" valueReference="9" causality="parameter" variability="fixed" start="0"/>
  </ModelVariables>
  <ModelStructure>
    <Output valueReference="0"/>
    <Output valueReference="1"/>
    <Output valueReference="8"/>
    <ContinuousStateDerivative valueReference="2"/>
    <ContinuousStateDerivative valueReference="3"/>
    <InitialUnknown valueReference="2"/>
    <InitialUnknown valueReference="3"/>
    <InitialUnknown valueReference="8"/>
    <EventIndicator valueReference="0"/>
  </ModelStructure>
</fmiModelDescription>
