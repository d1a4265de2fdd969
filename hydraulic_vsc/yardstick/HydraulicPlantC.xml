<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="2.0" modelName="HydraulicPlantC" guid="{8c4e810f-3df3-4a00-8276-176fa3c9f000}"
  description="The actuator of Table 1 in C, other names and units (a stand-in for another tool's FMU)"
  generationTool="gcc, by hand" variableNamingConvention="flat" numberOfEventIndicators="0">
  <CoSimulation modelIdentifier="HydraulicPlantC" canHandleVariableCommunicationStepSize="true"/>
  <UnitDefinitions>
    <Unit name="1"/>
    <Unit name="kN"><BaseUnit kg="1" m="1" s="-2" factor="1000"/></Unit>
    <Unit name="mm"><BaseUnit m="1" factor="0.001"/></Unit>
    <Unit name="m/s"><BaseUnit m="1" s="-1"/></Unit>
    <Unit name="bar"><BaseUnit kg="1" m="-1" s="-2" factor="100000"/></Unit>
    <Unit name="s"><BaseUnit s="1"/></Unit>
  </UnitDefinitions>
  <DefaultExperiment startTime="0" stopTime="10" stepSize="0.003"/>
  <ModelVariables>
    <ScalarVariable name="valve_cmd" valueReference="0" causality="input" variability="continuous" description="valve command"><Real unit="1" start="0"/></ScalarVariable>
    <ScalarVariable name="force" valueReference="1" causality="output" variability="continuous" initial="exact" description="hydraulic force"><Real unit="kN" start="0"/></ScalarVariable>
    <ScalarVariable name="position" valueReference="2" causality="output" variability="continuous" initial="exact" description="piston position"><Real unit="mm" start="0"/></ScalarVariable>
    <ScalarVariable name="velocity" valueReference="3" causality="output" variability="continuous" initial="exact" description="piston velocity"><Real unit="m/s" start="0"/></ScalarVariable>
    <ScalarVariable name="pressure_in" valueReference="4" causality="output" variability="continuous" initial="exact" description="inlet chamber pressure"><Real unit="bar" start="91.3549"/></ScalarVariable>
    <ScalarVariable name="pressure_out" valueReference="5" causality="output" variability="continuous" initial="exact" description="outlet chamber pressure"><Real unit="bar" start="91.3549"/></ScalarVariable>
    <ScalarVariable name="valve_lag" valueReference="6" causality="parameter" variability="fixed" initial="exact" description="valve time constant, 0 for a static valve"><Real unit="s" start="0.035" min="0"/></ScalarVariable>
  </ModelVariables>
  <ModelStructure>
    <Outputs>
      <Unknown index="2" dependencies=""/>
      <Unknown index="3" dependencies=""/>
      <Unknown index="4" dependencies=""/>
      <Unknown index="5" dependencies=""/>
      <Unknown index="6" dependencies=""/>
    </Outputs>
  </ModelStructure>
</fmiModelDescription>
