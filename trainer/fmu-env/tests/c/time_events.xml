<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="2.0" modelName="TimeEvents" guid="{fmu-env-time-events}" generationTool="fmu-env tests" numberOfEventIndicators="0">
  <ModelExchange modelIdentifier="time_events"/>
  <DefaultExperiment startTime="0" stopTime="2" stepSize="0.1"/>
  <ModelVariables>
    <ScalarVariable name="x" valueReference="0" causality="output" variability="continuous" initial="exact"><Real start="0"/></ScalarVariable>
    <ScalarVariable name="der(x)" valueReference="1" causality="local" variability="continuous"><Real derivative="1"/></ScalarVariable>
    <ScalarVariable name="a" valueReference="2" causality="local" variability="discrete" initial="exact"><Real start="1"/></ScalarVariable>
    <ScalarVariable name="u" valueReference="3" causality="input" variability="continuous"><Real start="0" min="-1" max="1"/></ScalarVariable>
    <ScalarVariable name="reward" valueReference="4" causality="output" variability="continuous" initial="calculated"><Real/></ScalarVariable>
    <ScalarVariable name="events" valueReference="5" causality="local" variability="discrete" initial="exact"><Real start="0"/></ScalarVariable>
    <ScalarVariable name="period" valueReference="6" causality="parameter" variability="fixed" initial="exact"><Real start="0.37"/></ScalarVariable>
    <ScalarVariable name="seed" valueReference="7" causality="parameter" variability="fixed" initial="exact"><Integer start="0"/></ScalarVariable>
  </ModelVariables>
  <ModelStructure>
    <Outputs><Unknown index="1"/><Unknown index="5"/></Outputs>
    <Derivatives><Unknown index="2"/></Derivatives>
    <InitialUnknowns><Unknown index="2"/><Unknown index="5"/></InitialUnknowns>
  </ModelStructure>
</fmiModelDescription>
