<?xml version="1.0" encoding="UTF-8"?>
<!-- Optional bystander pedestrians: they cross the west and east arms and walk round the north-west corner,
     away from the ego's straight path (south to north). Fixed periods; striping dawdling 0 is set in the run
     options (vpi_sumo.simulation.sumocfg), so they walk at exactly desiredMaxSpeed. -->
<routes>
    <!-- SUMO reads route files in departure order: keep the flows sorted by begin. -->
    <vType id="bystander" vClass="pedestrian" length="0.25" width="0.5" desiredMaxSpeed="1.3" speedDev="0"
           color="120,120,60"/>
    <!-- north to south side of the west arm over crossing :C_c3, starting 20 m from the junction -->
    <personFlow id="by_cross_W" type="bystander" begin="2" end="3600" period="30" departPos="20">
        <walk from="C2W" to="W2C" arrivalPos="118"/>
    </personFlow>
    <!-- along the sidewalks round the north-west corner (walking area :C_w0), no crossing -->
    <personFlow id="by_corner_NW" type="bystander" begin="5" end="3600" period="35" departPos="40">
        <walk from="C2W" to="N2C" arrivalPos="98"/>
    </personFlow>
    <!-- north to south side of the east arm over crossing :C_c1 -->
    <personFlow id="by_cross_E" type="bystander" begin="9" end="3600" period="40" departPos="98">
        <walk from="E2C" to="C2E" arrivalPos="40"/>
    </personFlow>
</routes>
