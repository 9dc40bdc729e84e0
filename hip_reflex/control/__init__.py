"""
One torque per tick: the Commander, its collaborators, the followers and the LQR.

``commander`` (the state machine that turns each estimate, and a detected
push, into the tick's command: ``command``, ``commander_config``) and its
collaborators: ``sensor_guard`` (staleness), ``cold_start`` (the first push
waits for the identification), ``model_gate`` (the identified model, trust in
it, the re-designed gain), ``followers`` (controller name -> follower),
``open_loop`` (the paper's primitive played by the clock), ``orbit_tail`` and
``efforts``; for the nodes, ``commander_keeper`` (the Commander rebuilt
between pushes when a setting changes) and ``best_effort`` (its time limit).
The closed-loop followers that track or re-solve a running primitive:
``tracking_follower`` and ``replanning_follower`` on ``follower_base``, with
``closed_loop_config`` and the stable ``orbit`` (``replanner`` re-exports
them).  ``lqr`` (the standing LQR, paper Eq. 39) and ``control_defaults``
(the deployed model and gains).  Depends on the layers below it; the ROS
nodes (:mod:`hip_reflex.nodes`) are thin adapters around it.
"""
