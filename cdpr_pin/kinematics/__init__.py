"""Kinematics core (thesis Ch. 2): orientation parametrizations, spatial helpers, the
numpy reference cable/swivel-pulley model and its closed-form Jacobians."""
