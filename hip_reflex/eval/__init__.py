"""
Evaluation tooling: episodes, faults, the demo, bags, plots, reports.

Nothing on the robot's control path imports this package (a test checks
it): it runs the reflex (without ROS in ``evaluation``, through the ROS
graph in ``live_trial`` and ``demo_graph``) and measures it.
"""
