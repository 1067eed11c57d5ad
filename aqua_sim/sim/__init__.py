"""The robot and its flight: the MJCF model and hydrostatics (``robot``), hydrodynamics
(``hydro``) and added mass (``added_mass``), the model in one water with its wrench
(``physics``), flipper thrust and allocation (``thrust``), the attitude and depth autopilot
(``control``) and its settings (``autopilot``, ``autopilot.yaml``), quaternions
(``rotations``), gesture configs and setpoint schedules (``gestures``), the episode loop
(``simulate``), its output (``trajectory``) and whether it flew the gesture as written
(``flight``).

Nothing here renders: the renderer receives only a :class:`~aqua_sim.sim.trajectory.Trajectory`.
"""
