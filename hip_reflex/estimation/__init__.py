"""
From sensor samples to the state the controller acts on.

``estimator`` (joint + IMU samples to the LIPFM state; their data in
``samples``, their checks in ``sample_checks``), ``stamp_reference`` and
``tick_period`` (the receiver's clock and the measured control period),
``detector`` (push detection and the Table 1 case), ``adaptation`` (online
identification of the torque gains: the model gate) and ``identification``
(the same fit offline).  Depends on :mod:`hip_reflex.model`.
"""
