<?xml version="1.0" encoding="UTF-8"?>
<!-- Optional background traffic on the other arms: fixed departure periods (no random arrivals), so a run is
     repeatable for a given seed. About 560 vehicles/h in total. Vehicle lanes start at index 1 (0 is the
     sidewalk), hence departLane="best". -->
<routes>
    <!-- SUMO reads route files in departure order: keep the flows sorted by begin. -->
    <vType id="background_car" vClass="passenger" length="4.5" width="1.8" minGap="2.5" accel="2.6" decel="4.5"
           sigma="0.5" speedDev="0.05" color="150,150,150"/>
    <flow id="bg_E_W" type="background_car" begin="0" end="3600" period="20" from="E2C" to="C2W"
          departLane="best" departSpeed="max"/>
    <flow id="bg_N_S" type="background_car" begin="3" end="3600" period="30" from="N2C" to="C2S"
          departLane="best" departSpeed="max"/>
    <flow id="bg_W_E" type="background_car" begin="7" end="3600" period="20" from="W2C" to="C2E"
          departLane="best" departSpeed="max"/>
    <flow id="bg_E_S" type="background_car" begin="12" end="3600" period="45" from="E2C" to="C2S"
          departLane="best" departSpeed="max"/>
</routes>
