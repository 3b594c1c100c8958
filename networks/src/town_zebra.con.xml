<?xml version="1.0" encoding="UTF-8"?>
<!-- Marked zebra crossings on all four arms: pedestrians have priority (link state M for the cars). -->
<connections>
    <crossing node="C" edges="N2C C2N" priority="true" width="4.0"/>
    <crossing node="C" edges="E2C C2E" priority="true" width="4.0"/>
    <crossing node="C" edges="S2C C2S" priority="true" width="4.0"/>
    <crossing node="C" edges="W2C C2W" priority="true" width="4.0"/>
</connections>
