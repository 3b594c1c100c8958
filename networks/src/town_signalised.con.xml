<?xml version="1.0" encoding="UTF-8"?>
<!-- Marked crossings on all four arms, controlled by the traffic light at C. -->
<connections>
    <crossing node="C" edges="N2C C2N" width="4.0"/>
    <crossing node="C" edges="E2C C2E" width="4.0"/>
    <crossing node="C" edges="S2C C2S" width="4.0"/>
    <crossing node="C" edges="W2C C2W" width="4.0"/>
</connections>
