"""
The robot and its reduced model: what every other layer reads.

``robot_model`` (the 4-DoF biped's masses, lengths and limits), ``lipfm``
(the linear inverted pendulum plus flywheel it reduces to, paper section 3),
``leg_kinematics`` (joint angles to the whole-robot CoM), ``virtual_leg``
(LIPFM torque to joint efforts, paper Eqs. 1-2), and Table 1 of the paper
with the posture quantities it shares with the solver (``table1``,
``posture``).  Depends on nothing else in the package.
"""
