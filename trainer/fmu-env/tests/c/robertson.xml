<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="2.0" modelName="Robertson" guid="{fmu-env-robertson}" generationTool="fmu-env tests" numberOfEventIndicators="0">
  <ModelExchange modelIdentifier="robertson"/>
  <DefaultExperiment startTime="0" stopTime="40" stepSize="0.5"/>
  <ModelVariables>
    <ScalarVariable name="y1" valueReference="0" causality="output" variability="continuous" initial="exact"><Real start="1"/></ScalarVariable>
    <ScalarVariable name="y2" valueReference="1" causality="output" variability="continuous" initial="exact"><Real start="0"/></ScalarVariable>
    <ScalarVariable name="y3" valueReference="2" causality="output" variability="continuous" initial="exact"><Real start="0"/></ScalarVariable>
    <ScalarVariable name="der(y1)" valueReference="3" causality="local" variability="continuous"><Real derivative="1"/></ScalarVariable>
    <ScalarVariable name="der(y2)" valueReference="4" causality="local" variability="continuous"><Real derivative="2"/></ScalarVariable>
    <ScalarVariable name="der(y3)" valueReference="5" causality="local" variability="continuous"><Real derivative="3"/></ScalarVariable>
    <ScalarVariable name="u" valueReference="6" causality="input" variability="continuous"><Real start="0" min="-0.01" max="0.01"/></ScalarVariable>
    <ScalarVariable name="reward" valueReference="7" causality="output" variability="continuous" initial="calculated"><Real/></ScalarVariable>
    <ScalarVariable name="seed" valueReference="8" causality="parameter" variability="fixed" initial="exact"><Integer start="0"/></ScalarVariable>
  </ModelVariables>
  <ModelStructure>
    <Outputs><Unknown index="1"/><Unknown index="2"/><Unknown index="3"/><Unknown index="8"/></Outputs>
    <Derivatives><Unknown index="4"/><Unknown index="5"/><Unknown index="6"/></Derivatives>
    <InitialUnknowns><Unknown index="4"/><Unknown index="5"/><Unknown index="6"/><Unknown index="8"/></InitialUnknowns>
  </ModelStructure>
</fmiModelDescription>
