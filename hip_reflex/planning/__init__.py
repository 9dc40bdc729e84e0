"""
The bang-bang-bang hip-torque primitive: solved and limited.

``primitives`` (the primitive and its torque profile), ``solver`` (STB, ATB,
UTB: duration T and switching fractions a, b, paper section 4; built on
``closed_form``, ``utb``, ``universal`` and ``solver_bounds``), ``batch``
(the vectorised solve for maps and sweeps), ``limits`` (pitch and friction
peaks along a primitive), ``remainder`` (what is left of a running
primitive, solved directly) and ``time_optimal`` (the least recovery time
of any bounded torque, a reference for the reflex's speed).  Depends on
:mod:`hip_reflex.model`.
"""
