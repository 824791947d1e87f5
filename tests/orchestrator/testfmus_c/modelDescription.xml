<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="2.0" modelName="CCounter"
  guid="{8c4e810f-3df3-4a00-8276-176fa3c9f000}"
  description="C test FMU of the orchestrator (tests/orchestrator/testfmus_c/ccounter.c)"
  generationTool="hand-written" variableNamingConvention="flat" numberOfEventIndicators="0">
  <CoSimulation modelIdentifier="CCounter" canHandleVariableCommunicationStepSize="true"
    canNotUseMemoryManagementFunctions="true" canGetAndSetFMUstate="false"
    canSerializeFMUstate="false" providesDirectionalDerivative="false"/>
  <UnitDefinitions>
    <Unit name="m"><BaseUnit m="1"/></Unit>
    <Unit name="m.s"><BaseUnit m="1" s="1"/></Unit>
    <Unit name="s"><BaseUnit s="1"/></Unit>
  </UnitDefinitions>
  <LogCategories>
    <Category name="logStatusWarning"/>
    <Category name="logStatusError"/>
  </LogCategories>
  <DefaultExperiment startTime="0" stopTime="1" stepSize="0.1"/>
  <ModelVariables>
    <ScalarVariable name="k" valueReference="0" causality="parameter" variability="fixed"
      description="gain of y = k u">
      <Real start="2"/>
    </ScalarVariable>
    <ScalarVariable name="fail_time" valueReference="1" causality="parameter"
      variability="fixed" description="fmi2DoStep returns fmi2Error from this time on (s)">
      <Real start="1e300" unit="s"/>
    </ScalarVariable>
    <ScalarVariable name="u" valueReference="2" causality="input" variability="continuous"
      description="input">
      <Real start="0" unit="m"/>
    </ScalarVariable>
    <ScalarVariable name="y" valueReference="3" causality="output" variability="continuous"
      description="k u">
      <Real unit="m"/>
    </ScalarVariable>
    <ScalarVariable name="x" valueReference="4" causality="output" variability="continuous"
      initial="exact" description="sum of u h over the steps">
      <Real start="0" unit="m.s"/>
    </ScalarVariable>
    <ScalarVariable name="u_max" valueReference="5" causality="parameter"
      variability="fixed" description="fmi2SetReal returns fmi2Error for a larger u">
      <Real start="1e300" unit="m"/>
    </ScalarVariable>
    <ScalarVariable name="n0" valueReference="0" causality="parameter" variability="fixed"
      description="count at the start">
      <Integer start="0"/>
    </ScalarVariable>
    <ScalarVariable name="count" valueReference="1" causality="output" variability="discrete"
      initial="exact" description="n0 + steps done">
      <Integer start="0"/>
    </ScalarVariable>
    <ScalarVariable name="hold" valueReference="0" causality="parameter" variability="fixed"
      description="true: x is not integrated">
      <Boolean start="false"/>
    </ScalarVariable>
    <ScalarVariable name="b_in" valueReference="1" causality="input" variability="discrete"
      description="Boolean input">
      <Boolean start="false"/>
    </ScalarVariable>
    <ScalarVariable name="b_out" valueReference="2" causality="output" variability="discrete"
      description="b_in">
      <Boolean/>
    </ScalarVariable>
    <ScalarVariable name="trace" valueReference="0" causality="parameter" variability="fixed"
      description="file the call record is appended to at fmi2FreeInstance (empty: none)">
      <String start=""/>
    </ScalarVariable>
    <ScalarVariable name="crash_time" valueReference="6" causality="parameter"
      variability="fixed" description="fmi2DoStep logs an error and aborts the process from this time on (s)">
      <Real start="1e300" unit="s"/>
    </ScalarVariable>
    <ScalarVariable name="log_thread" valueReference="3" causality="parameter"
      variability="fixed" description="true: each step logs from a thread of its own">
      <Boolean start="false"/>
    </ScalarVariable>
    <ScalarVariable name="hang_terminate" valueReference="4" causality="parameter"
      variability="fixed" description="true: fmi2Terminate never returns">
      <Boolean start="false"/>
    </ScalarVariable>
  </ModelVariables>
  <ModelStructure>
    <Outputs>
      <Unknown index="4" dependencies="3"/>
      <Unknown index="5" dependencies=""/>
      <Unknown index="8" dependencies=""/>
      <Unknown index="11" dependencies="10"/>
    </Outputs>
    <InitialUnknowns>
      <Unknown index="4"/>
      <Unknown index="11"/>
    </InitialUnknowns>
  </ModelStructure>
</fmiModelDescription>
