"""
ROS 2 adapters of the reflex (the only part of hip_reflex that imports rclpy).

``disturbance_classifier``, ``primitive_generator`` and ``lqr_fallback`` are
rclpy nodes with a pure per-tick ``step``; ``reflex_node`` composes them in
one process with one executor and one sensor subscription.  See
``docs/nodes.md``.
"""
