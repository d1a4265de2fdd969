<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="2.0" modelName="Feedthrough" guid="{0b1e2c3d-4f5a-4b6c-8d7e-feedf00d0001}"
  description="y = a u + b at once: direct feedthrough (tests only)"
  generationTool="gcc, by hand" variableNamingConvention="flat" numberOfEventIndicators="0">
  <CoSimulation modelIdentifier="Feedthrough" canHandleVariableCommunicationStepSize="true"/>
  <DefaultExperiment startTime="0" stopTime="1" stepSize="0.1"/>
  <ModelVariables>
    <ScalarVariable name="u" valueReference="0" causality="input" variability="continuous" description="input"><Real start="0"/></ScalarVariable>
    <ScalarVariable name="y" valueReference="1" causality="output" variability="continuous" initial="calculated" description="a u + b"><Real/></ScalarVariable>
    <ScalarVariable name="a" valueReference="2" causality="parameter" variability="tunable" initial="exact" description="gain"><Real start="1"/></ScalarVariable>
    <ScalarVariable name="b" valueReference="3" causality="parameter" variability="tunable" initial="exact" description="offset"><Real start="0"/></ScalarVariable>
  </ModelVariables>
  <ModelStructure>
    <Outputs>
      <Unknown index="2" dependencies="1"/>
    </Outputs>
    <InitialUnknowns>
      <Unknown index="2" dependencies="1 3 4"/>
    </InitialUnknowns>
  </ModelStructure>
</fmiModelDescription>
