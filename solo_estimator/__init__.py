"""Solo-12 state estimator: pure core (``estimator``, ``base_kf``, ``orientation``,
``joint_filter``, ``kinematics``) and its ROS node (``node``)."""
