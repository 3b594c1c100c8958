<?xml version="1.0" encoding="UTF-8"?>
<!-- Town-like 4-way urban intersection: junction C at the origin, arm ends 150 m out on each axis.
     Zebra variant: C is a priority junction (N-S over E-W) with zebra crossings (town_zebra.con.xml). -->
<nodes>
    <node id="C" x="0.0" y="0.0" type="priority"/>
    <node id="N" x="0.0" y="150.0" type="priority"/>
    <node id="E" x="150.0" y="0.0" type="priority"/>
    <node id="S" x="0.0" y="-150.0" type="priority"/>
    <node id="W" x="-150.0" y="0.0" type="priority"/>
</nodes>
