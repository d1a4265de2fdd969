<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="2.0" modelName="Echo" guid="{0b1e2c3d-4f5a-4b6c-8d7e-ec40ec40ec40}"
  description="y_k = u + k at once; y2 declared independent of u, which it is not (tests only)"
  generationTool="gcc, by hand" variableNamingConvention="flat" numberOfEventIndicators="0">
  <CoSimulation modelIdentifier="Echo" canHandleVariableCommunicationStepSize="true"/>
  <DefaultExperiment startTime="0" stopTime="1" stepSize="0.1"/>
  <ModelVariables>
    <ScalarVariable name="u" valueReference="0" causality="input" variability="continuous" description="input"><Real start="0"/></ScalarVariable>
    <ScalarVariable name="y1" valueReference="1" causality="output" variability="continuous" initial="calculated" description="u + 1, declared on u"><Real/></ScalarVariable>
    <ScalarVariable name="y2" valueReference="2" causality="output" variability="continuous" initial="calculated" description="u + 2, declared independent of u"><Real/></ScalarVariable>
    <ScalarVariable name="y3" valueReference="3" causality="output" variability="continuous" initial="calculated" description="u + 3, no dependencies attribute"><Real/></ScalarVariable>
  </ModelVariables>
  <ModelStructure>
    <Outputs>
      <Unknown index="2" dependencies="1"/>
      <Unknown index="3" dependencies=""/>
      <Unknown index="4"/>
    </Outputs>
    <InitialUnknowns>
      <Unknown index="2" dependencies="1"/>
      <Unknown index="3" dependencies="1"/>
      <Unknown index="4" dependencies="1"/>
    </InitialUnknowns>
  </ModelStructure>
</fmiModelDescription>
