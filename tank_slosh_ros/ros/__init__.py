"""The ROS 2 side of tank_slosh_ros: the live monitor node and its message adapters.

Everything here imports rclpy and the message packages; the estimator it adapts
(``tank_slosh_ros.estimator``) and the physics do not.  Modules:

- ``qos``: the QoS profiles of the node's topics;
- ``conversions``: ROS messages to estimator inputs and estimator outputs to messages;
- ``diagnostics``: the ``/diagnostics`` and ``rollover/status`` arrays;
- ``markers``: the RViz ``MarkerArray`` of the tank and its liquid;
- ``parameters``: parameter declaration from ``tank_slosh_ros.config.PARAMETERS`` and
  run-time validation;
- ``node``: ``MonitorNode``, the node ``tank_slosh_monitor``;
- ``executor``: the rclpy executors ``tank-slosh monitor`` spins it on, and the spin loop.
"""
