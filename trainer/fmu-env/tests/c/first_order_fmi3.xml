<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="3.0" modelName="FirstOrder3" instantiationToken="{fmu-env-first-order-3}" generationTool="fmu-env tests">
  <CoSimulation modelIdentifier="first_order3" canHandleVariableCommunicationStepSize="true"/>
  <DefaultExperiment startTime="0.5" stopTime="1.5" stepSize="0.25"/>
  <ModelVariables>
    <Float64 name="u" valueReference="0" causality="input" variability="continuous" start="0" min="-3" max="1"/>
    <Float64 name="x" valueReference="1" causality="output" variability="continuous" initial="calculated"/>
    <Float64 name="tau" valueReference="6" causality="parameter" variability="fixed" initial="exact" start="1"/>
    <UInt64 name="seed" valueReference="7" causality="parameter" variability="fixed" initial="exact" start="0"/>
    <Float64 name="history" valueReference="9" causality="local" variability="continuous"><Dimension start="3"/></Float64>
  </ModelVariables>
  <ModelStructure>
    <Output valueReference="1"/>
  </ModelStructure>
</fmiModelDescription>
