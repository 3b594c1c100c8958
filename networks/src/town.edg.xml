<?xml version="1.0" encoding="UTF-8"?>
<!-- Each arm: 2 lanes per direction, 3.5 m lanes, a 3 m sidewalk (lane 0) on the right of each direction,
     40 km/h. N-S (the ego's road) has priority over E-W at the zebra variant. -->
<edges>
    <edge id="N2C" from="N" to="C" priority="3" numLanes="2" speed="11.11" width="3.5" sidewalkWidth="3.0"/>
    <edge id="C2N" from="C" to="N" priority="3" numLanes="2" speed="11.11" width="3.5" sidewalkWidth="3.0"/>
    <edge id="S2C" from="S" to="C" priority="3" numLanes="2" speed="11.11" width="3.5" sidewalkWidth="3.0"/>
    <edge id="C2S" from="C" to="S" priority="3" numLanes="2" speed="11.11" width="3.5" sidewalkWidth="3.0"/>
    <edge id="E2C" from="E" to="C" priority="2" numLanes="2" speed="11.11" width="3.5" sidewalkWidth="3.0"/>
    <edge id="C2E" from="C" to="E" priority="2" numLanes="2" speed="11.11" width="3.5" sidewalkWidth="3.0"/>
    <edge id="W2C" from="W" to="C" priority="2" numLanes="2" speed="11.11" width="3.5" sidewalkWidth="3.0"/>
    <edge id="C2W" from="C" to="W" priority="2" numLanes="2" speed="11.11" width="3.5" sidewalkWidth="3.0"/>
</edges>
