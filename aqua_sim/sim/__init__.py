"""The robot and its flight: the MJCF model and hydrostatics (``robot``), hydrodynamics
(``hydro``), flipper thrust and allocation (``thrust``), the attitude and depth autopilot
(``control``), quaternions (``rotations``), gesture configs and setpoint schedules
(``gestures``), the physics loop (``simulate``) and its output (``trajectory``).

Nothing here renders: the renderer receives only a :class:`~aqua_sim.sim.trajectory.Trajectory`.
"""
