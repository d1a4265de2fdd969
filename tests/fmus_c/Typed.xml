<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="2.0" modelName="Typed" guid="{7e1c0a2b-3d4e-4f50-9a6b-7c8d9e0f1a2b}"
  description="Every FMI 2.0 type in and out, no direct feedthrough (tests only)"
  generationTool="gcc, by hand" variableNamingConvention="flat" numberOfEventIndicators="0">
  <CoSimulation modelIdentifier="Typed" canHandleVariableCommunicationStepSize="true"/>
  <TypeDefinitions>
    <SimpleType name="Mode"><Enumeration><Item name="off" value="1"/><Item name="low" value="2"/><Item name="high" value="3"/></Enumeration></SimpleType>
  </TypeDefinitions>
  <DefaultExperiment startTime="0" stopTime="1" stepSize="0.1" tolerance="1e-5"/>
  <ModelVariables>
    <ScalarVariable name="r" valueReference="0" causality="input" variability="continuous" description="a Real input"><Real start="0"/></ScalarVariable>
    <ScalarVariable name="r_sum" valueReference="1" causality="output" variability="continuous" initial="exact" description="the integral of scale r"><Real start="0"/></ScalarVariable>
    <ScalarVariable name="scale" valueReference="2" causality="parameter" variability="tunable" initial="exact" description="a Real parameter"><Real start="1"/></ScalarVariable>
    <ScalarVariable name="n" valueReference="0" causality="input" variability="discrete" description="an Integer input"><Integer start="0"/></ScalarVariable>
    <ScalarVariable name="count" valueReference="1" causality="output" variability="discrete" initial="exact" description="the sum of inc n over the steps"><Integer start="0"/></ScalarVariable>
    <ScalarVariable name="inc" valueReference="2" causality="parameter" variability="tunable" initial="exact" description="an Integer parameter"><Integer start="1" min="-5" max="5"/></ScalarVariable>
    <ScalarVariable name="mode" valueReference="3" causality="input" variability="discrete" description="an Enumeration input"><Enumeration declaredType="Mode" start="1"/></ScalarVariable>
    <ScalarVariable name="level" valueReference="4" causality="output" variability="discrete" initial="exact" description="the mode of the last step"><Enumeration declaredType="Mode" start="1"/></ScalarVariable>
    <ScalarVariable name="flag" valueReference="0" causality="input" variability="discrete" description="a Boolean input"><Boolean start="false"/></ScalarVariable>
    <ScalarVariable name="on" valueReference="1" causality="output" variability="discrete" initial="exact" description="the flag of the last step"><Boolean start="false"/></ScalarVariable>
    <ScalarVariable name="label" valueReference="0" causality="parameter" variability="fixed" initial="exact" description="a String parameter"><String start="typed"/></ScalarVariable>
    <ScalarVariable name="name" valueReference="1" causality="output" variability="discrete" initial="exact" description="the label with ! added"><String start="typed!"/></ScalarVariable>
    <ScalarVariable name="tolerance" valueReference="3" causality="output" variability="discrete" initial="exact" description="the tolerance setupExperiment gave (0: none)"><Real start="0"/></ScalarVariable>
  </ModelVariables>
  <ModelStructure>
    <Outputs>
      <Unknown index="2" dependencies=""/>
      <Unknown index="5" dependencies=""/>
      <Unknown index="8" dependencies=""/>
      <Unknown index="10" dependencies=""/>
      <Unknown index="12" dependencies=""/>
      <Unknown index="13" dependencies=""/>
    </Outputs>
  </ModelStructure>
</fmiModelDescription>
