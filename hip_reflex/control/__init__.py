"""
One torque per tick: the Commander, its followers and the LQR it hands over to.

``commander`` (the state machine that turns each estimate, and a detected
push, into the tick's command), ``replanner`` (the closed-loop followers that
track or re-solve a running primitive: ``tracking_follower`` and
``replanning_follower`` on ``follower_base``, with ``closed_loop_config`` and
the stable ``orbit``), ``lqr`` (the standing LQR, paper
Eq. 39) and ``control_defaults`` (the deployed model and gains).  Depends on
the layers below it; the ROS nodes (:mod:`hip_reflex.nodes`) are thin
adapters around it.
"""
