<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="2.0" modelName="Oscillator" guid="{fmu-env-oscillator}" generationTool="fmu-env tests" numberOfEventIndicators="1">
  <ModelExchange modelIdentifier="oscillator"/>
  <DefaultExperiment startTime="0" stopTime="10" stepSize="0.05"/>
  <ModelVariables>
    <ScalarVariable name="x" valueReference="0" causality="output" variability="continuous" initial="exact"><Real start="0"/></ScalarVariable>
    <ScalarVariable name="v" valueReference="1" causality="output" variability="continuous" initial="exact"><Real start="0"/></ScalarVariable>
    <ScalarVariable name="der(x)" valueReference="2" causality="local" variability="continuous"><Real derivative="1"/></ScalarVariable>
    <ScalarVariable name="der(v)" valueReference="3" causality="local" variability="continuous"><Real derivative="2"/></ScalarVariable>
    <ScalarVariable name="k" valueReference="4" causality="parameter" variability="fixed" initial="exact"><Real start="4"/></ScalarVariable>
    <ScalarVariable name="c" valueReference="5" causality="parameter" variability="fixed" initial="exact"><Real start="0.1"/></ScalarVariable>
    <ScalarVariable name="wall" valueReference="6" causality="parameter" variability="fixed" initial="exact"><Real start="-1.5"/></ScalarVariable>
    <ScalarVariable name="u" valueReference="7" causality="input" variability="continuous"><Real start="0" min="-1" max="1"/></ScalarVariable>
    <ScalarVariable name="reward" valueReference="8" causality="output" variability="continuous" initial="calculated"><Real/></ScalarVariable>
    <ScalarVariable name="seed" valueReference="9" causality="parameter" variability="fixed" initial="exact"><Integer start="0"/></ScalarVariable>
  </ModelVariables>
  <ModelStructure>
    <Outputs><Unknown index="1"/><Unknown index="2"/><Unknown index="9"/></Outputs>
    <Derivatives><Unknown index="3"/><Unknown index="4"/></Derivatives>
    <InitialUnknowns><Unknown index="3"/><Unknown index="4"/><Unknown index="9"/></InitialUnknowns>
  </ModelStructure>
</fmiModelDescription>
