<?xml version="1.0" encoding="utf-8"?>
<MTConnectDevices xmlns:mt="urn:mtconnect.org:MTConnectDevices:2.7"
  xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance"
  xmlns="urn:mtconnect.org:MTConnectDevices:2.7"
  xsi:schemaLocation="urn:mtconnect.org:MTConnectDevices:2.7 ./schemas/MTConnectDevices_2.7.xsd">
  <Header deviceModelChangeTime="2022-06-17T16:33:21.188094Z" creationTime="2013-04-02T03:40:04Z"
    assetBufferSize="1024" sender="localhost" assetCount="0" version="2.0" instanceId="1"
    bufferSize="131072"/>
  <Devices>
    <Device uuid="OKUMA.123456" name="OKUMA" id="OKUMA.123456">
      <Description model="MULT_U3000" manufacturer="OKUMA" serialNumber="123456">Okuma MTConnect
        Adapter</Description>
      <Configuration>
        <CoordinateSystems>
          <CoordinateSystem id="world" type="WORLD">
            <Origin>0 0 0</Origin>
          </CoordinateSystem>
          <CoordinateSystem id="base" type="BASE" parentIdRef="world">
            <Transformation>
              <Translation>0 0 0</Translation>
              <Rotation>0 0 0</Rotation>
            </Transformation>
          </CoordinateSystem>
          <CoordinateSystem id="machine" type="MACHINE" parentIdRef="base">
            <Transformation>
              <Translation>4702.959 4773.5319 4304.9867</Translation>
              <!-- <Translation>5207.691 4773.5319 4304.9867</Translation> -->
              <Rotation>0 0 0</Rotation>
            </Transformation>
          </CoordinateSystem>
          <CoordinateSystem id="machine_r" type="MACHINE" parentIdRef="base">
            <Transformation>
              <Translation>0 0 3966.2</Translation>
              <Rotation>0 0 0</Rotation>
            </Transformation>
          </CoordinateSystem>
          <CoordinateSystem id="work" type="OBJECT" parentIdRef="machine">
            <Transformation>
              <Translation>0 0 0</Translation>
              <Rotation>0 0 0</Rotation>
            </Transformation>
          </CoordinateSystem>
        </CoordinateSystems>
        <SolidModel id="devicemodel" mediaType="OBJ" coordinateSystemIdRef="base"
          href="./objs/Okuma-F.obj" units="MILLIMETER" nativeUnits="MILLIMETER">
          <Transformation>
            <Translation>0 0 2000</Translation>
            <Rotation>180 90 0</Rotation>
          </Transformation>
        </SolidModel>
      </Configuration>
      <DataItems>
        <DataItem category="EVENT" id="Lavail" type="AVAILABILITY" name="avail"/>
        <DataItem id="Lfmode" name="fmode" category="EVENT" type="FUNCTIONAL_MODE"/>
        <DataItem category="EVENT" id="OS" name="OperatingSystem" type="OPERATING_SYSTEM"/>
        <DataItem category="EVENT" id="OSMan" name="OperatingSystemManufacture"
          subType="MANUFACTURER" type="OPERATING_SYSTEM"/>
        <DataItem category="EVENT" id="OSVer" name="OperatingSystemVersion" subType="VERSION"
          type="OPERATING_SYSTEM"/>
        <DataItem category="EVENT" id="OSAll" name="OperatingSystemAll" subType="ALL"
          type="OPERATING_SYSTEM"/>
        <DataItem category="EVENT" id="OSInst" name="OperatingSystemInstallDate"
          subType="INSTALL_DATE" type="OPERATING_SYSTEM"/>
        <DataItem category="EVENT" id="App" name="Application" type="APPLICATION"/>
        <DataItem category="EVENT" id="AppMan" name="ApplicationManufacture" subType="MANUFACTURER"
          type="APPLICATION"/>
        <DataItem category="EVENT" id="AppVer" name="ApplicationVersion" subType="VERSION"
          type="APPLICATION"/>
        <DataItem category="EVENT" id="AppRel" name="ApplicationReleaseDate" subType="RELEASE_DATE"
          type="APPLICATION"/>
        <DataItem category="EVENT" id="AppAll" name="ApplicationAll" subType="ALL"
          type="APPLICATION"/>
      </DataItems>
      <Components>
        <Structures id="struct">
          <Components>
            <Structure id="x_axis">
              <Configuration>
                <SolidModel id="xaxis" mediaType="OBJ" solidModelIdRef="devicemodel"
                  itemRef="X_AXIS"/>
              </Configuration>
            </Structure>
            <Structure id="y_axis">
              <Configuration>
                <SolidModel id="yaxis" mediaType="OBJ" solidModelIdRef="devicemodel"
                  itemRef="Y_AXIS"/>
              </Configuration>
            </Structure>
            <Structure id="z1_axis">
              <Configuration>
                <SolidModel id="z1axis" mediaType="OBJ" solidModelIdRef="devicemodel"
                  itemRef="Z1_AXIS"/>
              </Configuration>
            </Structure>
            <Structure id="z4_axis">
              <Configuration>
                <SolidModel id="z2axis" mediaType="OBJ" solidModelIdRef="devicemodel"
                  itemRef="Z2_AXIS"/>
              </Configuration>
            </Structure>
            <Structure id="b_axis">
              <Configuration>
                <SolidModel id="baxis" mediaType="OBJ" solidModelIdRef="devicemodel"
                  itemRef="B_AXIS"/>
              </Configuration>
            </Structure>
            <Structure id="c1_axis">
              <Configuration>
                <SolidModel id="c1axis" mediaType="OBJ" solidModelIdRef="devicemodel"
                  itemRef="C1_AXIS"/>
              </Configuration>
            </Structure>
            <Structure id="c2_axis">
              <Configuration>
                <SolidModel id="c2axis" mediaType="OBJ" solidModelIdRef="devicemodel"
                  itemRef="C2_AXIS"/>
              </Configuration>
            </Structure>
            <!-- 
            <Structure id="c3_axis">
              <Configuration>
                <SolidModel id="c3axis" mediaType="OBJ" solidModelIdRef="devicemodel" itemRef="C3_AXIS"/>
              </Configuration>              
            </Structure> 
            -->
          </Components>
        </Structures>
        <Axes name="Axes" id="Laxes1">
          <Components>
            <!-- Standard Linear X axis respect to A turret-->
            <Linear name="X" id="Lx1">
              <Configuration>
                <Motion actuation="DIRECT" coordinateSystemIdRef="machine" id="x1motion"
                  type="PRISMATIC">
                  <Transformation>
                    <Translation>0 0 0</Translation>
                    <Rotation>0 0 0</Rotation>
                  </Transformation>
                  <Axis>0.5 0 0</Axis>
                </Motion>
                <Relationships>
                  <ComponentRelationship id="x1ParentRel" idRef="z1_axis" type="PARENT"/>
                  <ComponentRelationship id="x1ChildRel" idRef="x_axis" type="CHILD"/>
                </Relationships>
                <Specifications>
                  <Specification id="x1LengthSpec" type="LENGTH" units="MILLIMETER">
                    <Nominal>650</Nominal>
                  </Specification>
                  <Specification id="x1LinearForceSpec" type="LINEAR_FORCE" units="NEWTON">
                    <Maximum>5200</Maximum>
                    <Minimum>0</Minimum>
                  </Specification>
                  <Specification id="x1RapidVelSpec" subType="RAPID" type="VELOCITY"
                    units="MILLIMETER/SECOND">
                    <Maximum>7000</Maximum>
                    <Minimum>1</Minimum>
                  </Specification>
                  <Specification id="x1ProgrammedVelSpec" subType="PROGRAMMED" type="VELOCITY"
                    units="MILLIMETER/SECOND">
                    <Maximum>7000</Maximum>
                    <Minimum>1</Minimum>
                  </Specification>
                </Specifications>
              </Configuration>
              <DataItems>
                <DataItem type="POSITION" subType="ACTUAL" category="SAMPLE" name="X1actm"
                  units="MILLIMETER" nativeUnits="MILLIMETER" coordinateSystemIdRef="machine"
                  id="LX1actm"/>
                <DataItem type="POSITION" subType="ACTUAL" category="SAMPLE" name="X1actw"
                  units="MILLIMETER" nativeUnits="MILLIMETER" coordinateSystemIdRef="work"
                  id="LX1actw"/>
                <DataItem type="LOAD" category="SAMPLE" name="X1load" units="PERCENT"
                  nativeUnits="PERCENT" id="LX1load"/>
              </DataItems>
            </Linear>

            <!-- Optional Linear W axis respect to B Turret-->
            <!-- Optional Linear W axis respect to C Turret-->
            <!-- YI1 axis respect to A turret-->
            <Linear name="Y" nativeName="Y" id="LYI1">
              <Configuration>
                <Motion actuation="DIRECT" coordinateSystemIdRef="machine" id="yi1motion"
                  type="PRISMATIC">
                  <Transformation>
                    <Translation>0 0 0</Translation>
                    <Rotation>0 0 0</Rotation>
                  </Transformation>
                  <Axis>0 1 0</Axis>
                </Motion>
                <Relationships>
                  <ComponentRelationship id="yi1ParentRel" idRef="x_axis" type="PARENT"/>
                  <ComponentRelationship id="yi1ChildRel" idRef="y_axis" type="CHILD"/>
                </Relationships>
                <Specifications>
                  <Specification id="yi1LengthSpec" type="LENGTH" units="MILLIMETER">
                    <Nominal>650</Nominal>
                  </Specification>
                  <Specification id="yi1LinearForceSpec" type="LINEAR_FORCE" units="NEWTON">
                    <Maximum>5200</Maximum>
                    <Minimum>0</Minimum>
                  </Specification>
                  <Specification id="yi1RapidVelSpec" subType="RAPID" type="VELOCITY"
                    units="MILLIMETER/SECOND">
                    <Maximum>7000</Maximum>
                    <Minimum>1</Minimum>
                  </Specification>
                  <Specification id="yi1ProgrammedVelSpec" subType="PROGRAMMED" type="VELOCITY"
                    units="MILLIMETER/SECOND">
                    <Maximum>7000</Maximum>
                    <Minimum>1</Minimum>
                  </Specification>
                </Specifications>
              </Configuration>
              <DataItems>
                <DataItem type="POSITION" subType="ACTUAL" category="SAMPLE" name="YI1actm"
                  units="MILLIMETER" nativeUnits="MILLIMETER" coordinateSystemIdRef="machine"
                  id="LYI1actm"/>
                <DataItem type="POSITION" subType="ACTUAL" category="SAMPLE" name="YI1actw"
                  units="MILLIMETER" nativeUnits="MILLIMETER" coordinateSystemIdRef="work"
                  id="LYI1actw"/>
                <DataItem type="LOAD" category="SAMPLE" name="YS1load" units="PERCENT"
                  nativeUnits="PERCENT" id="LYS1load"/>
              </DataItems>
            </Linear>

            <!-- Standard Linear X axis respect to B turret-->
            <!-- Standard Linear X axis respect to C turret-->
            <!-- Standard Linear Z axis respect to A turret-->
            <Linear name="Z1" id="Lz1">
              <Configuration>
                <Motion actuation="DIRECT" coordinateSystemIdRef="machine" id="z1motion"
                  type="PRISMATIC">
                  <Transformation>
                    <Translation>0 0 0</Translation>
                    <Rotation>0 0 0</Rotation>
                  </Transformation>
                  <Axis>0 0 1</Axis>
                </Motion>
                <Relationships>
                  <ComponentRelationship id="z1ParentRel" idRef="enclosure" type="PARENT"/>
                  <ComponentRelationship id="z1ChildRel" idRef="z1_axis" type="CHILD"/>
                </Relationships>
                <Specifications>
                  <Specification id="z1LengthSpec" type="LENGTH" units="MILLIMETER">
                    <Nominal>650</Nominal>
                  </Specification>
                  <Specification id="z1LinearForceSpec" type="LINEAR_FORCE" units="NEWTON">
                    <Maximum>5200</Maximum>
                    <Minimum>0</Minimum>
                  </Specification>
                  <Specification id="z1RapidVelSpec" subType="RAPID" type="VELOCITY"
                    units="MILLIMETER/SECOND">
                    <Maximum>7000</Maximum>
                    <Minimum>1</Minimum>
                  </Specification>
                  <Specification id="z1ProgrammedVelSpec" subType="PROGRAMMED" type="VELOCITY"
                    units="MILLIMETER/SECOND">
                    <Maximum>7000</Maximum>
                    <Minimum>1</Minimum>
                  </Specification>
                </Specifications>
              </Configuration>
              <DataItems>
                <DataItem type="POSITION" subType="ACTUAL" category="SAMPLE" name="Z1actm"
                  units="MILLIMETER" nativeUnits="MILLIMETER" coordinateSystemIdRef="machine"
                  id="LZ1actm"/>
                <DataItem type="POSITION" subType="ACTUAL" category="SAMPLE" name="Z1actw"
                  units="MILLIMETER" nativeUnits="MILLIMETER" coordinateSystemIdRef="work"
                  id="LZ1actw"/>
                <DataItem type="LOAD" category="SAMPLE" name="Z1load" units="PERCENT"
                  nativeUnits="PERCENT" id="LZ1load"/>
              </DataItems>
            </Linear>

            <!-- M Spindle SB on B Turret-->
            <!-- M Spindle SC on C Turret-->
            <!-- B Axis -->
            <Rotary name="B" nativeName="BA" id="Lb1">
              <Configuration>
                <Motion actuation="DIRECT" coordinateSystemIdRef="machine" id="bmotion"
                  type="REVOLUTE">
                  <Transformation>
                    <Translation>-623.423 1027.32 -993.652</Translation>
                    <Rotation>0 0 0</Rotation>
                  </Transformation>
                  <Axis>0 1 0</Axis>
                </Motion>
                <Relationships>
                  <ComponentRelationship idRef="y_axis" id="lb1axp" type="PARENT"/>
                  <ComponentRelationship idRef="b_axis" id="lb1axc" type="CHILD"/>
                </Relationships>
              </Configuration>
              <DataItems>
                <DataItem type="ANGLE" subType="ACTUAL" category="SAMPLE" name="B1actw"
                  units="DEGREE" nativeUnits="DEGREE" coordinateSystemIdRef="machine" id="LB1actw"/>
                <DataItem type="LOAD" category="SAMPLE" name="B1load" units="PERCENT"
                  nativeUnits="PERCENT" id="LB1load"/>
                <DataItem category="EVENT" id="LB1Mode" name="B1Mode" type="ROTARY_MODE">
                  <Constraints>
                    <Value>INDEX</Value>
                  </Constraints>
                </DataItem>
              </DataItems>
            </Rotary>

            <!-- YI2 axis respect to A turret-->
            <!-- YI3 axis respect to C turret-->
            <!-- Main Spindle-->
            <Rotary name="C1" nativeName="S" id="Lc1">
              <Configuration>
                <Motion actuation="DIRECT" coordinateSystemIdRef="machine" id="cmotion"
                  type="CONTINUOUS">
                  <Transformation>
                    <Translation>0 0 0</Translation>
                    <Rotation>0 0 0</Rotation>
                  </Transformation>
                  <Axis>0 0 1</Axis>
                </Motion>
                <Relationships>
                  <ComponentRelationship idRef="enclosure" id="lc1axp" type="PARENT"/>
                </Relationships>
              </Configuration>
              <DataItems>
                <DataItem type="ROTARY_VELOCITY" category="SAMPLE" name="S1speed" subType="ACTUAL"
                  units="REVOLUTION/MINUTE" nativeUnits="REVOLUTION/MINUTE" id="LS1speed"/>
                <DataItem type="ROTARY_VELOCITY" category="SAMPLE" name="S1cmd" subType="PROGRAMMED"
                  units="REVOLUTION/MINUTE" nativeUnits="REVOLUTION/MINUTE" id="LS1cmd"/>
                <DataItem type="ROTARY_VELOCITY_OVERRIDE" category="EVENT" name="S1ovr"
                  subType="PROGRAMMED" units="PERCENT" nativeUnits="PERCENT" id="LS1ovr"/>
                <DataItem type="LOAD" category="SAMPLE" name="S1load" units="PERCENT"
                  nativeUnits="PERCENT" id="LS1load"/>
                <DataItem category="EVENT" id="LS1Mode" name="S1Mode" type="ROTARY_MODE">
                  <Constraints>
                    <Value>SPINDLE</Value>
                  </Constraints>
                </DataItem>
                <DataItem type="CHUCK_STATE" category="EVENT" id="LS1ChuckState" name="S1ChuckState"/>
                <DataItem type="CUTTING_SPEED" subType="x:PATH_1" category="SAMPLE"
                  id="LS1SurfaceSpeedA" name="S1SurfaceSpeedA" units="MILLIMETER/SECOND"/>
              </DataItems>
            </Rotary>

            <!-- Standard Linear Z axis respect to B turret-->
            <!-- Standard Linear Z axis respect to C turret-->
            <!-- Optional Linear W axis respect to A Turret-->
            <Linear name="Z4" nativeName="WA" id="Lz4">
              <Configuration>
                <Motion actuation="DIRECT" coordinateSystemIdRef="machine_r" id="z4motion"
                  type="PRISMATIC">
                  <Transformation>
                    <Translation>0 0 0</Translation>
                    <Rotation>0 0 0</Rotation>
                  </Transformation>
                  <Axis>0 0 1</Axis>
                </Motion>
                <Relationships>
                  <ComponentRelationship id="z4ParentRel" idRef="enclosure" type="PARENT"/>
                  <ComponentRelationship id="z4ChildRel" idRef="z4_axis" type="CHILD"/>
                </Relationships>
                <Specifications>
                  <Specification id="z4LengthSpec" type="LENGTH" units="MILLIMETER">
                    <Nominal>650</Nominal>
                  </Specification>
                  <Specification id="z4LinearForceSpec" type="LINEAR_FORCE" units="NEWTON">
                    <Maximum>5200</Maximum>
                    <Minimum>0</Minimum>
                  </Specification>
                  <Specification id="z4RapidVelSpec" subType="RAPID" type="VELOCITY"
                    units="MILLIMETER/SECOND">
                    <Maximum>7000</Maximum>
                    <Minimum>1</Minimum>
                  </Specification>
                  <Specification id="z4ProgrammedVelSpec" subType="PROGRAMMED" type="VELOCITY"
                    units="MILLIMETER/SECOND">
                    <Maximum>7000</Maximum>
                    <Minimum>1</Minimum>
                  </Specification>
                </Specifications>
              </Configuration>
              <DataItems>
                <DataItem type="POSITION" subType="ACTUAL" category="SAMPLE" name="Z4actm"
                  units="MILLIMETER" nativeUnits="MILLIMETER" coordinateSystemIdRef="machine"
                  id="LZ4actm"/>
                <DataItem type="POSITION" subType="ACTUAL" category="SAMPLE" name="Z4actw"
                  units="MILLIMETER" nativeUnits="MILLIMETER" coordinateSystemIdRef="work"
                  id="LZ4actw"/>
                <DataItem type="LOAD" category="SAMPLE" name="Z4load" units="PERCENT"
                  nativeUnits="PERCENT" id="LZ4load"/>
              </DataItems>
            </Linear>


            <!-- Second Spindle - no spindle load-->
            <Rotary name="C2" nativeName="S" id="Lc2">
              <Configuration>
                <Motion actuation="DIRECT" coordinateSystemIdRef="machine_r" id="c2motion"
                  type="REVOLUTE">
                  <Transformation>
                    <Translation>0 0 0</Translation>
                    <Rotation>0 0 0</Rotation>
                  </Transformation>
                  <Axis>0 0 1</Axis>
                </Motion>
                <Relationships>
                  <ComponentRelationship id="c2ParentRel" idRef="z4_axis" type="PARENT"/>
                  <ComponentRelationship id="c2ChildRel" idRef="c2_axis" type="CHILD"/>
                </Relationships>
              </Configuration>
              <DataItems>
                <DataItem type="ROTARY_VELOCITY" category="SAMPLE" name="S2speed" subType="ACTUAL"
                  units="REVOLUTION/MINUTE" nativeUnits="REVOLUTION/MINUTE" id="LS2speed"/>
                <DataItem type="ROTARY_VELOCITY" category="SAMPLE" name="S2cmd" subType="PROGRAMMED"
                  units="REVOLUTION/MINUTE" nativeUnits="REVOLUTION/MINUTE" id="LS2cmd"/>
                <DataItem type="ROTARY_VELOCITY_OVERRIDE" category="EVENT" name="S2ovr"
                  subType="PROGRAMMED" units="PERCENT" nativeUnits="PERCENT" id="LS2ovr"/>
                <DataItem category="EVENT" id="LS2Mode" name="S2Mode" type="ROTARY_MODE">
                  <Constraints>
                    <Value>SPINDLE</Value>
                  </Constraints>
                </DataItem>
                <DataItem type="CHUCK_STATE" category="EVENT" id="LS2ChuckState" name="S2ChuckState"/>
                <DataItem type="CUTTING_SPEED" subType="x:PATH_1" category="SAMPLE"
                  id="LS2SurfaceSpeedA" name="S2SurfaceSpeedA" units="MILLIMETER/SECOND"/>
              </DataItems>
            </Rotary>

            <!-- Main Spindle/CA-axis-->
            <Rotary name="C3" nativeName="CA" id="Lc3">
              <Configuration>
                <Motion actuation="DIRECT" coordinateSystemIdRef="machine" id="c3motion"
                  type="REVOLUTE">
                  <Transformation>
                    <Translation>0 0 0</Translation>
                    <Rotation>0 0 0</Rotation>
                  </Transformation>
                  <Axis>0 0 1</Axis>
                </Motion>
                <Relationships>
                  <ComponentRelationship id="c2parent" idRef="z4_axis" type="PARENT"/>
                  <ComponentRelationship id="c2child" idRef="c2_axis" type="PARENT"/>
                </Relationships>
              </Configuration>
              <DataItems>
                <DataItem type="ANGLE" subType="ACTUAL" category="SAMPLE" name="C3actm"
                  units="DEGREE" nativeUnits="DEGREE" coordinateSystemIdRef="machine" id="LC3actm"/>
                <DataItem type="ANGLE" subType="ACTUAL" category="SAMPLE" name="C3actw"
                  units="DEGREE" nativeUnits="DEGREE" coordinateSystemIdRef="work" id="LC3actw"/>
                <DataItem type="LOAD" category="SAMPLE" name="C3load" units="PERCENT"
                  nativeUnits="PERCENT" id="LC3load"/>
                <DataItem category="EVENT" id="LC3Mode" name="C3Mode" type="ROTARY_MODE">
                  <Constraints>
                    <Value>INDEX</Value>
                  </Constraints>
                </DataItem>
              </DataItems>
            </Rotary>
            <!-- Main Spindle/CB-axis-->
            <!-- Main Spindle/CC-axis-->
            <!-- M Spindle SA on A turret-->
            <Rotary name="C6" id="Lc6" nativeName="SA">
              <DataItems>
                <DataItem type="ROTARY_VELOCITY" category="SAMPLE" name="S6speed" subType="ACTUAL"
                  units="REVOLUTION/MINUTE" nativeUnits="REVOLUTION/MINUTE" id="LS6speed"/>
                <DataItem type="ROTARY_VELOCITY" category="SAMPLE" name="S6cmd" subType="PROGRAMMED"
                  units="REVOLUTION/MINUTE" nativeUnits="REVOLUTION/MINUTE" id="LS6cmd"/>
                <DataItem type="ROTARY_VELOCITY_OVERRIDE" category="EVENT" name="S6ovr"
                  subType="PROGRAMMED" units="PERCENT" nativeUnits="PERCENT" id="LS6ovr"/>
                <DataItem type="LOAD" category="SAMPLE" name="S6load" units="PERCENT"
                  nativeUnits="PERCENT" id="LS6load"/>
                <DataItem category="EVENT" id="LS6Mode" name="S6Mode" type="ROTARY_MODE">
                  <Constraints>
                    <Value>SPINDLE</Value>
                  </Constraints>
                </DataItem>
              </DataItems>
            </Rotary>

          </Components>
        </Axes>
        <Controller name="Controller" id="Lct1">
          <DataItems>
            <DataItem type="EMERGENCY_STOP" name="estop" category="EVENT" id="Lestop"/>
            <DataItem type="SYSTEM" category="CONDITION" id="Lsystem" name="system"/>
            <DataItem type="CONTROLLER_MODE" name="pmode" category="EVENT" id="Lpmode"/>
            <DataItem type="PROGRAM" name="pprogram" category="EVENT" id="Lpprogram"/>
            <DataItem type="EXECUTION" name="pexecution" category="EVENT" id="Lpexecution"/>
            <DataItem type="PATH_FEEDRATE_OVERRIDE" subType="PROGRAMMED" name="pFovr"
              category="EVENT" units="PERCENT" nativeUnits="PERCENT" id="LpFovr"/>
            <DataItem type="PART_COUNT" name="ppartcount" category="EVENT" id="Lppartcount"/>
            <DataItem type="EQUIPMENT_TIMER" subType="WORKING" category="SAMPLE" id="Lp1ETWorking"
              nativeUnits="SECOND" units="SECOND" name="p1ETWorking"/>
            <DataItem type="EQUIPMENT_TIMER" subType="OPERATING" category="SAMPLE"
              id="Lp1ETOperating" nativeUnits="SECOND" units="SECOND" name="p1ETOperating"/>
            <DataItem type="EQUIPMENT_TIMER" subType="LOADED" category="SAMPLE" id="Lp1ETLoaded"
              nativeUnits="SECOND" units="SECOND" name="p1ETLoaded"/>
            <!-- OKUMA CUSTOM TAG - START-->
            <DataItem type="ACCUMULATED_TIME" subType="x:TOTAL_OPERATING_TIME" category="SAMPLE"
              id="LpTotalOperatingTime" name="pTotalOperatingTime"/>
            <DataItem type="ACCUMULATED_TIME" subType="x:TOTAL_RUNNING_TIME" category="SAMPLE"
              id="LpTotalRunningTime" name="pTotalRunningTime"/>
            <DataItem type="ACCUMULATED_TIME" subType="x:TOTAL_CUTTING_TIME" category="SAMPLE"
              id="LpTotalCuttingTime" name="pTotalCuttingTime"/>
            <DataItem type="ACCUMULATED_TIME" subType="x:TOTAL_SPINDLE_RUN_TIME" category="SAMPLE"
              id="LpTotalSpindleRunTime" name="pTotalSpindleRunTime"/>
            <DataItem type="ACCUMULATED_TIME" subType="x:OPERATING_TIME" category="SAMPLE"
              id="LpOperatingTime" name="pOperatingTime"/>
            <DataItem type="ACCUMULATED_TIME" subType="x:RUNNING_TIME" category="SAMPLE"
              id="LpRunningTime" name="pRunningTime"/>
            <DataItem type="ACCUMULATED_TIME" subType="x:CUTTING_TIME" category="SAMPLE"
              id="LpCuttingTime" name="pCuttingTime"/>
            <DataItem type="ACCUMULATED_TIME" subType="x:SPINDLE_RUN_TIME" category="SAMPLE"
              id="LpSpindleRunTime" name="pSpindleRunTime"/>
            <!--(.*)|UNAVAILABLE-->
            <!-- Any combination of n:value and/or n:Infinity/n:INFINITY-->
            <!-- Sample: 1:-1.123 2:Infinity 3:INFINITY 4:3.123 5:+123 ....-->
            <DataItem type="VARIABLE" subType="x:COMMON" category="EVENT" id="Lp1CommonVariable"
              name="p1CommonVariable" representation="DATA_SET"/>
            <DataItem type="PROGRAM_HEADER" name="p1ProgramHeader" category="EVENT"
              id="Lp1ProgramHeader"/>
            <DataItem type="PALLET_ID" name="p1PalletID" category="EVENT" id="Lp1PalletID"/>
            <DataItem category="EVENT" id="Lp1CMOMachineAxisLock" name="p1CMOMachineAxisLock"
              subType="MACHINE_AXIS_LOCK" type="CONTROLLER_MODE_OVERRIDE"/>
            <DataItem category="EVENT" id="Lp1CMOSinglBlock" name="p1CMOSinglBlock"
              subType="SINGLE_BLOCK" type="CONTROLLER_MODE_OVERRIDE"/>
            <DataItem category="EVENT" id="Lp1CMODryRun" name="p1CMODryRun" subType="DRY_RUN"
              type="CONTROLLER_MODE_OVERRIDE"/>
            <DataItem category="EVENT" id="Lp1CMOOptionalStop" name="p1CMOOptionalStop"
              subType="OPTIONAL_STOP" type="CONTROLLER_MODE_OVERRIDE"/>
            <DataItem type="FIXTURE_ID" name="p1FixtureId" category="EVENT" id="Lp1FixtureId"/>
          </DataItems>
          <Components>
            <!-- Path 1 related to upper A/H1 turret-->
            <Path id="Lp1" name="path">
              <DataItems>
                <DataItem type="PATH_FEEDRATE" subType="ACTUAL" name="p1Fact" category="SAMPLE"
                  id="Lp1Fact" units="MILLIMETER/SECOND" nativeUnits="MILLIMETER/MINUTE"/>
                <DataItem type="BLOCK" name="p1block" category="EVENT" id="Lp1block"/>
                <DataItem type="LINE_LABEL" name="p1linelabel" category="EVENT" id="Lp1linelabel"/>
                <DataItem type="LINE_NUMBER" subType="ABSOLUTE" name="p1linenumber" category="EVENT"
                  id="Lp1linenumber"/>
                <DataItem type="PATH_FEEDRATE" subType="PROGRAMMED" name="p1Fcmd" category="SAMPLE"
                  id="Lp1Fcmd" units="MILLIMETER/SECOND" nativeUnits="MILLIMETER/MINUTE"/>
                <DataItem type="PATH_POSITION" subType="ACTUAL" name="p1LPathPos" category="SAMPLE"
                  units="MILLIMETER_3D" nativeUnits="MILLIMETER_3D" coordinateSystem="WORK"
                  id="Lp1LPathPos"/>
                <!-- Tool Path related to upper A/H1 turret-->
                <DataItem type="TOOL_NUMBER" name="p1CurrentTool" category="EVENT"
                  id="Lp1CurrentTool"/>
                <DataItem type="TOOL_ASSET_ID" name="p1ToolAssetId" category="EVENT"
                  id="Lp1ToolAssetId"/>
                <!-- OKUMA CUSTOM TAG - START-->
                <DataItem type="LINE_NUMBER" category="EVENT" id="Lp1BlockNumber"
                  name="p1BlockNumber"/>
                <DataItem type="PATH_FEEDRATE_PER_REVOLUTION" subType="ACTUAL" name="p1Fract"
                  category="SAMPLE" id="Lp1Fract"/>
                <DataItem type="PATH_FEEDRATE_PER_REVOLUTION" subType="PROGRAMMED" name="p1Frcmd"
                  category="SAMPLE" id="Lp1Frcmd"/>
                <!-- OKUMA CUSTOM TAG - END-->
                <DataItem type="CUTTING_SPEED" subType="ACTUAL" category="SAMPLE"
                  id="LS1CuttingSpeedA" name="S1CuttingSpeedA" units="MILLIMETER/SECOND"/>
              </DataItems>
            </Path>
            <!-- Path 2 related to B turret-->
            <!-- Path 3 related to C turret-->
          </Components>
        </Controller>
        <Systems id="LSystems1" name="Systems1">
          <Components>
            <Coolant id="LCoolantSystem1" name="CoolantSystem1">
              <DataItems>
                <DataItem category="CONDITION" id="LCoolantSystem1_cond" name="CoolantSystem1_cond"
                  type="SYSTEM"/>
              </DataItems>
            </Coolant>
            <Electric id="LElectricSystem1" name="ElectricSystem1">
              <DataItems>
                <DataItem category="CONDITION" id="LElectricSystem1_cond"
                  name="ElectricSystem1_cond" type="SYSTEM"/>
              </DataItems>
            </Electric>
            <Hydraulic id="LHydraulicSystem1" name="HydraulicSystem1">
              <DataItems>
                <DataItem category="CONDITION" id="LHydraulicSystem1_cond"
                  name="HydraulicSystem1_cond" type="SYSTEM"/>
              </DataItems>
            </Hydraulic>
            <Lubrication id="LLubricationSystem1" name="LubricationSystem1">
              <DataItems>
                <DataItem category="CONDITION" id="LLubricationSystem_cond"
                  name="LubricationSystem1_cond" type="SYSTEM"/>
              </DataItems>
            </Lubrication>
            <Pneumatic id="LPneumaticSystem1" name="PneumaticSystem1">
              <DataItems>
                <DataItem category="CONDITION" id="LPneumaticSystem1_cond"
                  name="PneumaticSystem1_cond" type="SYSTEM"/>
              </DataItems>
            </Pneumatic>
          </Components>
        </Systems>
        <Auxiliaries id="LAux1">
          <Components>
            <Loader id="LLoaderSystem1" name="LoaderSystem1">
              <DataItems>
                <DataItem category="CONDITION" id="LLoaderSystem1_cond" name="LoaderSystem1_cond"
                  type="SYSTEM"/>
              </DataItems>
            </Loader>
            <WasteDisposal id="LWasteDisposalSystem1" name="WasteDisposalSystem1">
              <DataItems>
                <DataItem category="CONDITION" id="LWasteDisposalSystem1_cond"
                  name="WasteDisposalSystem1_cond" type="SYSTEM"/>
              </DataItems>
            </WasteDisposal>
            <ToolingDelivery id="LToolingDeliverySystem1" name="ToolingDeliverySystem1">
              <DataItems>
                <DataItem category="CONDITION" id="LToolingDeliverySystem1_cond"
                  name="ToolingDeliverySystem1_cond" type="SYSTEM"/>
              </DataItems>
            </ToolingDelivery>
            <BarFeeder id="LBarFeederSystem1" name="BarFeederSystem1">
              <DataItems>
                <DataItem category="CONDITION" id="LBarFeederSystem1_cond"
                  name="BarFeederSystem1_cond" type="SYSTEM"/>
              </DataItems>
            </BarFeeder>
          </Components>
        </Auxiliaries>
        <Resources id="resources" name="resources">
          <Components>
            <Personnel id="personnel" name="personnel">
              <DataItems>
                <DataItem category="EVENT" id="MachineOperator" name="MachineOperator" type="USER"
                  subType="OPERATOR"/>
                <DataItem category="EVENT" id="MachineMaintenance" name="MachineMaintenance"
                  type="USER" subType="MAINTENANCE"/>
                <DataItem category="EVENT" id="MachineSetup" name="MachineSetup" type="USER"
                  subType="SET_UP"/>
              </DataItems>
            </Personnel>
          </Components>
        </Resources>
        <Enclosure id="enclosure" name="enclosure">
          <Configuration>
            <SolidModel id="MachineEnclosure" mediaType="OBJ" itemRef="FLOOR"
              solidModelIdRef="devicemodel" coordinateSystemIdRef="machine"/>
          </Configuration>
          <DataItems>
            <DataItem id="insidetemp" type="TEMPERATURE" name="cabinettemp" category="SAMPLE"
              units="CELSIUS"/>
          </DataItems>
        </Enclosure>
      </Components>
    </Device>
		<Device id="d1" uuid="Mazak" name="Mazak">
			<Description>Mazak VRX C600</Description>
			<DataItems>
				<DataItem id="avail" type="AVAILABILITY" category="EVENT"/>
				<DataItem id="functionalmode" type="FUNCTIONAL_MODE" category="EVENT"/>
				<DataItem category="EVENT" id="emloaded" subType="LOADED" type="EQUIPMENT_MODE"/>
				<DataItem category="EVENT" id="emworking" subType="WORKING" type="EQUIPMENT_MODE"/>
				<DataItem category="EVENT" id="emoperating" subType="OPERATING" type="EQUIPMENT_MODE"/>
				<DataItem category="EVENT" id="empowered" subType="POWERED" type="EQUIPMENT_MODE"/>
				<DataItem category="EVENT" id="emdelay" subType="DELAY" type="EQUIPMENT_MODE"/>
				<DataItem id="operatingsystem" type="OPERATING_SYSTEM" category="EVENT"/>
				<DataItem id="osmfg" type="OPERATING_SYSTEM" category="EVENT" subType="MANUFACTURER"/>
				<DataItem id="osversion" type="OPERATING_SYSTEM" category="EVENT" subType="VERSION"/>
				<DataItem id="gui" type="APPLICATION" category="EVENT"/>
				<DataItem id="guimfg" type="APPLICATION" category="EVENT" subType="MANUFACTURER"/>
				<DataItem id="guiversion" type="APPLICATION" category="EVENT" subType="VERSION"/>
			</DataItems>
			<Configuration>
				<CoordinateSystems>
					<CoordinateSystem id="mbase" type="BASE">
						<Origin>0 0 0</Origin>
					</CoordinateSystem>
					<CoordinateSystem id="machcoord" type="MACHINE" parentIdRef="mbase">
						<Transformation>
							<Translation>0 0 0</Translation>
							<Rotation>0 0 0</Rotation>
						</Transformation>
					</CoordinateSystem>
					<CoordinateSystem id="workcoord" type="OBJECT" parentIdRef="machcoord">
						<Transformation>
							<Translation>0 0 0</Translation>
							<Rotation>0 0 0</Rotation>
						</Transformation>
					</CoordinateSystem>
				</CoordinateSystems>
			</Configuration>
			<Components>
				<Structures id="mstruct">
					<Configuration>
						<SolidModel id="model" mediaType="OBJ" href="./objs/mazak-fixture.obj" coordinateSystemIdRef="base" nativeUnits="x:METER">
							<Transformation>
								<Translation>0 0 860</Translation>
								<Rotation>0 0 0</Rotation>
							</Transformation>
						</SolidModel>
					</Configuration>
					<Components>
						<Link id="xaxism" name="X_AXIS">
							<Configuration>
								<SolidModel id="x_model" mediaType="OBJ" itemRef="X_AXIS" solidModelIdRef="model" coordinateSystemIdRef="base"/>
							</Configuration>
						</Link>
						<Link id="yaxism" name="Y_AXIS">
							<Configuration>
								<SolidModel id="y_model" mediaType="OBJ" itemRef="Y_AXIS" solidModelIdRef="model" coordinateSystemIdRef="base"/>
							</Configuration>
						</Link>
						<Link id="zaxis" name="Z_AXIS">
							<Configuration>
								<SolidModel id="z_model" mediaType="OBJ" itemRef="Z_AXIS" solidModelIdRef="model" coordinateSystemIdRef="base"/>
							</Configuration>
						</Link>
						<Link id="table" name="TABLE">
							<Configuration>
								<SolidModel id="table_model" mediaType="OBJ" itemRef="TABLE" solidModelIdRef="model" coordinateSystemIdRef="base"/>
							</Configuration>
						</Link>
						<Link id="trundle" name="TRUNDLE">
							<Configuration>
								<SolidModel id="trundle_model" mediaType="OBJ" itemRef="TRUNDLE" solidModelIdRef="model" coordinateSystemIdRef="base"/>
							</Configuration>
						</Link>
					</Components>
				</Structures>
				<Axes id="a" name="base">
					<DataItems>
						<DataItem type="ACTUATOR" category="CONDITION" id="servo_cond"/>
						<DataItem type="SYSTEM" category="CONDITION" id="spindle_cond"/>
					</DataItems>
					<Components>
						<Linear id="x" name="X" nativeName="X">
							<Configuration>
								<Relationships>
									<ComponentRelationship id="xpar" type="PARENT" idRef="enclosurem"/>
									<ComponentRelationship id="xchi" type="CHILD" idRef="xaxism"/>
								</Relationships>
								<Motion id="xmotion" coordinateSystemIdRef="machcoord" type="PRISMATIC" actuation="DIRECT">
									<Transformation>
										<Translation>0 0 0</Translation>
										<Rotation>0 0 0</Rotation>
									</Transformation>
									<Axis>1.0 0 0</Axis>
								</Motion>
								<Specifications>
									<Specification id="spec001" type="LENGTH" units="MILLIMETER">
										<Nominal>650</Nominal>
									</Specification>
									<Specification id="spec002" type="LINEAR_FORCE" units="NEWTON">
										<Maximum>5200</Maximum>
										<Minimum>0</Minimum>
									</Specification>
									<Specification id="spec003" subType="RAPID" type="VELOCITY" units="MILLIMETER/SECOND">
										<Maximum>7000</Maximum>
										<Minimum>1</Minimum>
									</Specification>
									<Specification id="spec004" subType="PROGRAMMED" type="VELOCITY" units="MILLIMETER/SECOND">
										<Maximum>7000</Maximum>
										<Minimum>1</Minimum>
									</Specification>
								</Specifications>
							</Configuration>
							<DataItems>
								<DataItem type="POSITION" subType="ACTUAL" id="Xabs" category="SAMPLE" units="MILLIMETER" coordinateSystemIdRef="machcoord"/>
								<DataItem type="POSITION" subType="ACTUAL" id="Xpos" category="SAMPLE" units="MILLIMETER" coordinateSystemIdRef="workcoord"/>
								<DataItem type="POSITION" id="Xtravel" category="CONDITION"/>
								<DataItem type="LOAD" id="Xload" category="SAMPLE" units="PERCENT">
									<Filters>
										<Filter type="MINIMUM_DELTA">3</Filter>
									</Filters>
								</DataItem>
								<DataItem type="AXIS_FEEDRATE" id="Xfrt" category="SAMPLE" units="MILLIMETER/SECOND"/>
								<DataItem id="servotemp1" type="TEMPERATURE" category="SAMPLE" units="CELSIUS" compositionId="Xmotor">
									<Filters>
										<Filter type="MINIMUM_DELTA">.5</Filter>
									</Filters>
								</DataItem>
								<DataItem id="xaxisstate" type="AXIS_STATE" category="EVENT"/>
							</DataItems>
							<Compositions>
								<Composition id="Xballscrew" type="BALLSCREW"/>
								<Composition id="Xmotor" type="MOTOR"/>
							</Compositions>
						</Linear>
						<Linear id="y" name="Y" nativeName="Y">
							<Configuration>
								<Relationships>
									<ComponentRelationship id="ypar" type="PARENT" idRef="xaxism"/>
									<ComponentRelationship id="ychi" type="CHILD" idRef="yaxism"/>
								</Relationships>
								<Motion id="ymotion" coordinateSystemIdRef="machcoord" type="PRISMATIC" actuation="DIRECT" parentIdRef="xmotion">
									<Transformation>
										<Translation>0 0 0</Translation>
										<Rotation>0 0 0</Rotation>
									</Transformation>
									<Axis>0 1.0 0</Axis>
								</Motion>
								<Specifications>
									<Specification id="spec007" type="LENGTH" units="MILLIMETER">
										<Nominal>550</Nominal>
									</Specification>
									<Specification id="spec008" type="LINEAR_FORCE" units="NEWTON">
										<Maximum>5200</Maximum>
										<Minimum>0</Minimum>
									</Specification>
									<Specification id="spec009" subType="RAPID" type="VELOCITY" units="MILLIMETER/SECOND">
										<Maximum>7000</Maximum>
										<Minimum>1</Minimum>
									</Specification>
									<Specification id="spec010" subType="PROGRAMMED" type="VELOCITY" units="MILLIMETER/SECOND">
										<Maximum>7000</Maximum>
										<Minimum>1</Minimum>
									</Specification>
								</Specifications>
							</Configuration>
							<DataItems>
								<DataItem type="POSITION" subType="ACTUAL" id="Yabs" category="SAMPLE" units="MILLIMETER" coordinateSystemIdRef="machcoord"/>
								<DataItem type="POSITION" subType="ACTUAL" id="Ypos" category="SAMPLE" units="MILLIMETER" coordinateSystemIdRef="workcoord"/>
								<DataItem type="POSITION" id="Ytravel" category="CONDITION"/>
								<DataItem type="LOAD" id="Yload" category="SAMPLE" units="PERCENT">
									<Filters>
										<Filter type="MINIMUM_DELTA">3</Filter>
									</Filters>
								</DataItem>
								<DataItem type="AXIS_FEEDRATE" id="Yfrt" category="SAMPLE" units="MILLIMETER/SECOND"/>
								<DataItem id="servotemp2" type="TEMPERATURE" category="SAMPLE" units="CELSIUS" compositionId="Ymotor">
									<Filters>
										<Filter type="MINIMUM_DELTA">.5</Filter>
									</Filters>
								</DataItem>
								<DataItem id="yaxisstate" type="AXIS_STATE" category="EVENT"/>
							</DataItems>
							<Compositions>
								<Composition id="Yballscrew" type="BALLSCREW"/>
								<Composition id="Ymotor" type="MOTOR"/>
							</Compositions>
						</Linear>
						<Linear id="z" name="Z" nativeName="Z">
							<Configuration>
								<Relationships>
									<ComponentRelationship id="zpar" type="PARENT" idRef="yaxism"/>
									<ComponentRelationship id="zchi" type="CHILD" idRef="zaxis"/>
								</Relationships>
								<Motion id="zmotion" coordinateSystemIdRef="machcoord" type="PRISMATIC" actuation="DIRECT" parentIdRef="ymotion">
									<Transformation>
										<Translation>0 0 0</Translation>
										<Rotation>0 0 0</Rotation>
									</Transformation>
									<Axis>0 0 1.0</Axis>
								</Motion>
								<Specifications>
									<Specification id="spec013" type="LENGTH" units="MILLIMETER">
										<Nominal>530</Nominal>
									</Specification>
									<Specification id="spec014" type="LINEAR_FORCE" units="NEWTON">
										<Maximum>9600</Maximum>
										<Minimum>0</Minimum>
									</Specification>
									<Specification id="spec015" subType="RAPID" type="VELOCITY" units="MILLIMETER/SECOND">
										<Maximum>7000</Maximum>
										<Minimum>1</Minimum>
									</Specification>
									<Specification id="spec016" subType="PROGRAMMED" type="VELOCITY" units="MILLIMETER/SECOND">
										<Maximum>7000</Maximum>
										<Minimum>1</Minimum>
									</Specification>
								  <ProcessSpecification id="proc" type="TEMPERATURE" units="CELSIUS"/>								  
								</Specifications>
							</Configuration>
							<DataItems>
							  <DataItem id="tempspec" type="SPECIFICATION_LIMIT" category="EVENT" name="templimit" representation="DATA_SET">
							    <Definition>
							      <EntryDefinitions>
							        <EntryDefinition key="UPPER_LIMIT" type="TEMPERATURE" units="CELSIUS"/>
							        <EntryDefinition key="NOMINAL" type="TEMPERATURE" units="CELSIUS"/>
							        <EntryDefinition key="LOWER_LIMIT" type="TEMPERATURE" units="CELSIUS"/>
							      </EntryDefinitions>
							    </Definition>
							    <Relationships>
							      <SpecificationRelationship type="LIMIT" idRef="proc"/>
							      <DataItemRelationship type="OBSERVATION" idRef="temp"/>
							    </Relationships>
							  </DataItem>
							  <DataItem id="temp" type="TEMPERATURE" category="SAMPLE">
							    <Relationships>
							      <DataItemRelationship type="LIMIT" idRef="tempspec"/>
							    </Relationships>
							  </DataItem>
								<DataItem type="POSITION" subType="ACTUAL" id="Zabs" category="SAMPLE" units="MILLIMETER" coordinateSystemIdRef="machcoord"/>
								<DataItem type="POSITION" subType="ACTUAL" id="Zpos" category="SAMPLE" units="MILLIMETER" coordinateSystemIdRef="workcoord"/>
								<DataItem type="POSITION" id="Ztravel" category="CONDITION"/>
								<DataItem type="LOAD" id="Zload" category="SAMPLE" units="PERCENT">
									<Filters>
										<Filter type="MINIMUM_DELTA">3</Filter>
									</Filters>
								</DataItem>
								<DataItem type="AXIS_FEEDRATE" id="Zfrt" category="SAMPLE" units="MILLIMETER/SECOND"/>
								<DataItem id="servotemp3" type="TEMPERATURE" category="SAMPLE" units="CELSIUS" compositionId="Zmotor">
									<Filters>
										<Filter type="MINIMUM_DELTA">.5</Filter>
									</Filters>
								</DataItem>
								<DataItem id="zaxisstate" type="AXIS_STATE" category="EVENT"/>
							</DataItems>
							<Compositions>
								<Composition id="Zballscrew" type="BALLSCREW"/>
								<Composition id="Zmotor" type="MOTOR"/>
							</Compositions>
						</Linear>
						<Rotary id="c" name="C1" nativeName="S">
							<Configuration>
								<Relationships>
									<ComponentRelationship id="spar" type="PARENT" idRef="zaxis"/>
								</Relationships>
								<Motion id="c1motion" coordinateSystemIdRef="machcoord" type="CONTINUOUS" actuation="DIRECT" parentIdRef="zmotion">
									<Transformation>
										<Translation>0 0 0</Translation>
										<Rotation>0 0 0</Rotation>
									</Transformation>
									<Axis>0 0 1.0</Axis>
								</Motion>
								<Specifications>
									<Specification id="spec019" type="VELOCITY" units="REVOLUTION/MINUTE">
										<Maximum>12000</Maximum>
										<Minimum>0</Minimum>
									</Specification>
								</Specifications>
							</Configuration>
							<DataItems>
								<DataItem type="LOAD" id="Sload" category="SAMPLE" units="PERCENT">
									<Filters>
										<Filter type="MINIMUM_DELTA">3</Filter>
									</Filters>
								</DataItem>
								<DataItem type="ROTARY_VELOCITY" id="Srpm" category="SAMPLE" subType="ACTUAL" units="REVOLUTION/MINUTE">
									<Filters>
										<Filter type="MINIMUM_DELTA">5</Filter>
									</Filters>
								</DataItem>
								<DataItem type="TEMPERATURE" id="Stemp" category="SAMPLE" units="CELSIUS" compositionId="Cmotor">
									<Filters>
										<Filter type="MINIMUM_DELTA">.5</Filter>
									</Filters>
								</DataItem>
								<DataItem type="ROTARY_MODE" id="c2rfunc" category="EVENT">
									<Constraints>
										<Value>SPINDLE</Value>
									</Constraints>
								</DataItem>
								<DataItem type="LOAD" category="CONDITION" id="Sload_cond"/>
								<DataItem type="TEMPERATURE" category="CONDITION" id="Stemp_cond"/>
							</DataItems>
							<Compositions>
								<Composition id="Cmotor" type="MOTOR"/>
							</Compositions>
						</Rotary>
						<Rotary id="br" name="B" nativeName="B">
							<Configuration>
								<Relationships>
									<ComponentRelationship id="brpar" type="PARENT" idRef="enclosurem"/>
									<ComponentRelationship id="brchi" type="CHILD" idRef="trundle"/>
								</Relationships>
								<Motion id="bmotionm" coordinateSystemIdRef="machcoord" type="REVOLUTE" actuation="DIRECT">
									<Axis>0 -1.0 0</Axis>
								</Motion>
								<Specifications>
									<Specification id="spec027" type="ANGLE" units="DEGREE">
										<Maximum>120</Maximum>
										<Minimum>-30</Minimum>
									</Specification>
									<Specification id="spec024" type="TORQUE" units="NEWTON_METER">
										<Maximum>400</Maximum>
										<Minimum>0</Minimum>
									</Specification>
								</Specifications>
							</Configuration>
							<DataItems>
								<DataItem type="LOAD" id="Bload" category="SAMPLE" units="PERCENT">
									<Filters>
										<Filter type="MINIMUM_DELTA">3</Filter>
									</Filters>
								</DataItem>
								<DataItem type="ANGULAR_VELOCITY" id="Bfrt" category="SAMPLE" units="DEGREE/SECOND" nativeUnits="DEGREE/MINUTE"/>
								<DataItem type="ANGLE" id="Btravel" category="CONDITION"/>
								<DataItem type="ANGLE" coordinateSystemIdRef="machcoord" id="Babs" category="SAMPLE" subType="ACTUAL" units="DEGREE"/>
								<DataItem type="ANGLE" coordinateSystemIdRef="workcoord" id="Bpos" category="SAMPLE" subType="ACTUAL" units="DEGREE"/>
								<DataItem type="ROTARY_MODE" id="c3rfunc" category="EVENT">
									<Constraints>
										<Value>CONTOUR</Value>
										<Value>INDEX</Value>
									</Constraints>
								</DataItem>
								<DataItem id="baxisstate" type="AXIS_STATE" category="EVENT"/>
							</DataItems>
							<Compositions>
								<Composition id="Bmotor" type="MOTOR"/>
							</Compositions>
						</Rotary>
						<Rotary id="c2" name="C2" nativeName="C">
							<Configuration>
								<Relationships>
									<ComponentRelationship id="c2par" type="PARENT" idRef="trundle"/>
									<ComponentRelationship id="c2chi" type="CHILD" idRef="table"/>
								</Relationships>
								<Motion id="c2motionm" coordinateSystemIdRef="machcoord" type="REVOLUTE" actuation="DIRECT" parentIdRef="bmotionm">
									<Axis>0 0 -1.0</Axis>
								</Motion>
								<Specifications>
									<Specification id="spec031" type="ANGLE" units="DEGREE">
										<Maximum>360</Maximum>
										<Minimum>-360</Minimum>
									</Specification>
									<Specification id="spec032" type="TORQUE" units="NEWTON_METER">
										<Maximum>400</Maximum>
										<Minimum>0</Minimum>
									</Specification>
								</Specifications>
							</Configuration>
						
							<DataItems>
								<DataItem category="SAMPLE" id="Cload" type="LOAD" units="PERCENT">
									<Filters>
										<Filter type="MINIMUM_DELTA">3</Filter>
									</Filters>
								</DataItem>
								<DataItem category="CONDITION" id="Ctravel" type="ANGLE"/>
								<DataItem category="SAMPLE" id="Cfrt" nativeUnits="DEGREE/MINUTE" type="ANGULAR_VELOCITY" units="DEGREE/SECOND"/>
								<DataItem category="SAMPLE" coordinateSystemIdRef="machcoord" id="Cabs" subType="ACTUAL" type="ANGLE" units="DEGREE"/>
								<DataItem category="SAMPLE" coordinateSystemIdRef="workcoord" id="Cpos" subType="ACTUAL" type="ANGLE" units="DEGREE"/>
								<DataItem category="EVENT" id="crfunc" type="ROTARY_MODE">
									<Constraints>
										<Value>CONTOUR</Value>
										<Value>SPINDLE</Value>
										<Value>INDEX</Value>
									</Constraints>
								</DataItem>
								<DataItem category="CONDITION" id="S2load_cond" type="LOAD"/>
								<DataItem category="CONDITION" id="S2temp_cond" type="TEMPERATURE" compositionId="C2motor"/>
								<DataItem id="caxisstate" type="AXIS_STATE" category="EVENT"/>
							</DataItems>
							<Compositions>
								<Composition id="C2motor" type="MOTOR"/>
							</Compositions>
						</Rotary>
					</Components>
				</Axes>
				<Controller id="cont" name="controller">
					<DataItems>
						<DataItem type="COMMUNICATIONS" category="CONDITION" id="comms_cond"/>
						<DataItem type="LOGIC_PROGRAM" category="CONDITION" id="logic_cond"/>
						<DataItem type="SYSTEM" category="CONDITION" id="system_cond"/>
						<DataItem type="EMERGENCY_STOP" id="estop" category="EVENT"/>
						<DataItem type="ACCUMULATED_TIME" subType="x:AUTO" category="SAMPLE" id="auto_time" units="SECOND"/>
						<DataItem type="ACCUMULATED_TIME" subType="x:TOTAL" category="SAMPLE" id="total_time" units="SECOND"/>
						<DataItem type="ACCUMULATED_TIME" subType="x:CUT" category="SAMPLE" id="cut_time" units="SECOND"/>
						<DataItem category="SAMPLE" id="total_auto_cut_time" subType="x:TOTALCUTTIME" type="ACCUMULATED_TIME" units="SECOND"/>
						<DataItem type="PALLET_ID" id="pallet_num" category="EVENT"/>
					</DataItems>
					<Components>
						<Path id="path1" name="path">
							<DataItems>
								<DataItem id="orientation" type="ORIENTATION" category="SAMPLE" units="DEGREE_3D" coordinateSystemIdRef="workcoord"/>
								<DataItem id="pathpos" type="PATH_POSITION" category="SAMPLE" units="MILLIMETER_3D" coordinateSystemIdRef="workcoord"/>
								<DataItem id="peditmode" type="PROGRAM_EDIT" category="EVENT"/>
								<DataItem id="peditname" type="PROGRAM_EDIT_NAME" category="EVENT"/>
								<DataItem id="hd1chuckstate" type="CHUCK_STATE" category="EVENT"/>
								<DataItem category="EVENT" id="Frapidovr" subType="RAPID" type="PATH_FEEDRATE_OVERRIDE"/>
								<DataItem category="EVENT" id="Fovr" subType="PROGRAMMED" type="PATH_FEEDRATE_OVERRIDE"/>
								<DataItem category="EVENT" id="Sovr" type="ROTARY_VELOCITY_OVERRIDE"/>
								<DataItem type="PROGRAM" id="program" category="EVENT" subType="MAIN"/>
								<DataItem type="PROGRAM" subType="ACTIVE" id="activeprog" category="EVENT"/>
								<DataItem type="PART_COUNT" id="PartCountAct" category="EVENT"/>
								<DataItem type="PATH_FEEDRATE" id="Fact" category="SAMPLE" units="MILLIMETER/SECOND" subType="ACTUAL" coordinateSystem="WORK"/>
								<DataItem type="TOOL_NUMBER" id="Tool_number" category="EVENT"/>
								<DataItem type="TOOL_GROUP" id="Tool_group" category="EVENT"/>
								<DataItem type="TOOL_NUMBER" id="Tool_suffix" subType="x:SUFFIX" category="EVENT"/>
								<DataItem type="EXECUTION" id="execution" category="EVENT"/>
								<DataItem id="waitstate" type="WAIT_STATE" category="EVENT"/>
								<DataItem type="CONTROLLER_MODE" id="mode" category="EVENT"/>
								<DataItem type="PROGRAM_COMMENT" category="EVENT" id="program_cmt" subType="MAIN"/>
								<DataItem type="PROGRAM_COMMENT" subType="ACTIVE" category="EVENT" id="activeprogram_cmt"/>
								<DataItem type="MOTION_PROGRAM" category="CONDITION" id="motion_cond"/>
								<DataItem category="CONDITION" id="path_system" type="SYSTEM"/>
								<DataItem id="cmomachineaxislock" type="CONTROLLER_MODE_OVERRIDE" subType="MACHINE_AXIS_LOCK" category="EVENT"/>
								<DataItem id="cmosingleblock" type="CONTROLLER_MODE_OVERRIDE" subType="SINGLE_BLOCK" category="EVENT"/>
								<DataItem id="cmodryrun" type="CONTROLLER_MODE_OVERRIDE" subType="DRY_RUN" category="EVENT"/>
								<DataItem id="linelabel" type="LINE_LABEL" category="EVENT"/>
								<DataItem id="linenumber" type="LINE_NUMBER" category="EVENT" subType="INCREMENTAL"/>
								<DataItem id="cvars" type="VARIABLE" category="EVENT" representation="DATA_SET"/>
								<DataItem id="cspeed" type="CUTTING_SPEED" category="SAMPLE" subType="ACTUAL" units="MILLIMETER/SECOND"/>
								<DataItem id="workoffsettrans" type="TRANSLATION" category="EVENT" coordinateSystemIdRef="workcoord" units="MILLIMETER_3D"/>
								<DataItem id="workoffsetrot" type="ROTATION" category="EVENT" coordinateSystemIdRef="workcoord" units="DEGREE_3D"/>
								<DataItem id="woffset" type="WORK_OFFSET" category="EVENT"/>
							</DataItems>
						</Path>
					</Components>
				</Controller>
				<Door id="door1" name="door">
					<DataItems>
						<DataItem id="doorstate" type="DOOR_STATE" category="EVENT"/>
					</DataItems>
				</Door>
				<Parts id="parts">
					<Components>
						<PartOccurrence id="partocc">
							<DataItems>
								<DataItem id="part_uuid" type="PART_UNIQUE_ID" category="EVENT" />
							  <DataItem id="fixture_uuid" type="FIXTURE_ASSET_ID" category="EVENT" />
							</DataItems>
						</PartOccurrence>
					</Components>
				</Parts>
				<Systems id="systems" name="systems">
					<Components>
						<Electric name="electric" id="elec">
							<DataItems>
								<DataItem type="SYSTEM" category="CONDITION" id="electric_cond"/>
							</DataItems>
						</Electric>
						<Hydraulic name="hydraulic" id="hydraulic">
							<DataItems>
								<DataItem type="SYSTEM" category="CONDITION" id="hydra_cond"/>
							</DataItems>
						</Hydraulic>
						<Coolant name="coolant" id="coolant">
							<DataItems>
								<DataItem type="SYSTEM" category="CONDITION" id="coolant_cond"/>
								<DataItem id="cooltemp" type="TEMPERATURE" category="SAMPLE" units="CELSIUS">
									<Filters>
										<Filter type="MINIMUM_DELTA">.5</Filter>
									</Filters>
								</DataItem>
								<DataItem id="CONCENTRATION" type="CONCENTRATION" category="SAMPLE" units="PERCENT"/>
							</DataItems>
						</Coolant>
						<Pneumatic name="pneumatic" id="pneumatic">
							<DataItems>
								<DataItem type="SYSTEM" category="CONDITION" id="pneu_cond"/>
							</DataItems>
						</Pneumatic>
						<Lubrication id="lubrication" name="lubrication">
							<DataItems>
								<DataItem type="SYSTEM" category="CONDITION" id="lubrication_cond"/>
								<DataItem id="lubelevel" type="FILL_LEVEL" category="SAMPLE" units="PERCENT"/>
							</DataItems>
						</Lubrication>
					</Components>
				</Systems>
				<Auxiliaries id="Aux" name="auxiliaries">
					<Components>
						<Environmental id="room" name="environmental">
							<DataItems>
								<DataItem id="rmtmp1" type="TEMPERATURE" category="SAMPLE" units="CELSIUS">
									<Filters>
										<Filter type="MINIMUM_DELTA">.5</Filter>
									</Filters>
								</DataItem>
							</DataItems>
						</Environmental>
					</Components>
				</Auxiliaries>
				<Resources id="resourcesm" name="resources">
					<Components>
						<Personnel id="personnelm" name="personnel">
							<DataItems>
								<DataItem id="operator" type="USER" category="EVENT"/>
							</DataItems>
						</Personnel>
						<Materials id="materials" name="materials">
							<Components>
								<Stock id="procstock" name="stock">
									<DataItems>
										<DataItem id="stock" type="MATERIAL" category="EVENT"/>
									</DataItems>
								</Stock>
							</Components>
						</Materials>
					</Components>
				</Resources>
				<Enclosure id="enclosurem" name="enclosure">
					<Configuration>
						<SolidModel id="frame" mediaType="OBJ" itemRef="ENCLOSURE" solidModelIdRef="model" coordinateSystemIdRef="base"/>
					</Configuration>
					<DataItems>
						<DataItem id="insidetempm" type="TEMPERATURE" category="SAMPLE" units="CELSIUS"/>
					</DataItems>
				</Enclosure>
			</Components>
		</Device>    
  </Devices>
</MTConnectDevices>
