<?xml version="1.0" encoding="UTF-8"?>
<!-- Fixed-time programme of junction C (90 s cycle). Link indices: 0-3 from N2C, 4-7 from E2C, 8-11 from S2C,
     12-15 from W2C (right, straight x2, left), 16-19 the crossings over the N, E, S, W arms (:C_c0 .. :C_c3).
     Phase 0: N-S traffic green; crossings over the E and W arms walk (turning cars yield to them, state g).
     Phase 3: E-W traffic green; crossings over the N and S arms walk. The 5 s phases clear the crossings. -->
<tlLogics>
    <tlLogic id="C" type="static" programID="0" offset="0">
        <phase duration="37" state="gGGgrrrrgGGgrrrrrGrG"/>
        <phase duration="5"  state="gGGgrrrrgGGgrrrrrrrr"/>
        <phase duration="3"  state="yyyyrrrryyyyrrrrrrrr"/>
        <phase duration="37" state="rrrrgGGgrrrrgGGgGrGr"/>
        <phase duration="5"  state="rrrrgGGgrrrrgGGgrrrr"/>
        <phase duration="3"  state="rrrryyyyrrrryyyyrrrr"/>
    </tlLogic>
</tlLogics>
