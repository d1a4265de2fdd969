<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="2.0" modelName="Stop" guid="{0b1e2c3d-4f5a-4b6c-8d7e-5709f00d0002}"
  description="asks to end the simulation at stop_at (fmi2Discard, fmi2Terminated) (tests only)"
  generationTool="gcc, by hand" variableNamingConvention="flat" numberOfEventIndicators="0">
  <CoSimulation modelIdentifier="Stop" canHandleVariableCommunicationStepSize="true"/>
  <DefaultExperiment startTime="0" stopTime="1" stepSize="0.1"/>
  <ModelVariables>
    <ScalarVariable name="u" valueReference="0" causality="input" variability="continuous" description="input"><Real start="0"/></ScalarVariable>
    <ScalarVariable name="y" valueReference="1" causality="output" variability="continuous" initial="exact" description="integral of u"><Real start="0"/></ScalarVariable>
    <ScalarVariable name="stop_at" valueReference="2" causality="parameter" variability="fixed" initial="exact" description="time the model ends"><Real start="0.7"/></ScalarVariable>
    <ScalarVariable name="count" valueReference="0" causality="output" variability="discrete" initial="exact" description="steps done"><Integer start="0"/></ScalarVariable>
  </ModelVariables>
  <ModelStructure>
    <Outputs>
      <Unknown index="2" dependencies=""/>
      <Unknown index="4" dependencies=""/>
    </Outputs>
  </ModelStructure>
</fmiModelDescription>
