<?xml version="1.0" encoding="UTF-8"?>
<!-- The ego vehicle's type and its three routes from the south arm (see docs/network.md).
     speedDev="0" and sigma="0" make SUMO's own driver (the AUTOPILOT mode) exact and repeatable; the autopilot
     speed itself (70 % of the 40 km/h limit in the paper, or a drawn approach speed) is set per episode. -->
<routes>
    <vType id="ego" vClass="passenger" length="4.6" width="1.9" height="1.5" minGap="2.5"
           accel="2.6" decel="4.5" emergencyDecel="9.0" sigma="0" speedFactor="1" speedDev="0"
           color="0,110,220" guiShape="passenger/sedan"/>
    <route id="ego_straight" edges="S2C C2N"/>
    <route id="ego_left" edges="S2C C2W"/>
    <route id="ego_right" edges="S2C C2E"/>
</routes>
