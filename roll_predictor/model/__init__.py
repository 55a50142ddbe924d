"""The truck and its linear 3-DOF yaw-roll model (Takano et al. 2003): the first stage's facts.

* :mod:`.vehicle`: the parameter set (:class:`VehicleParams`), the paper's presets, YAML form.
* :mod:`.yaw_roll`: the continuous state-space matrices, mass matrix, coupling terms,
  steady-state gains (state ``[beta, r, phi_dot, phi]``, ISO 8855 / REP-103 axes, SI units).
* :mod:`.discrete`: exact zero-order-hold discretisation with Van Loan process noise, cached.
* :mod:`.load_transfer`: the load transfer ratio as a linear output of the state.
* :mod:`.steady_cornering`: steady turns with saturating tyres and load transfer.
* :mod:`.manoeuvres`, :mod:`.analysis`: open-loop manoeuvres and the linear analysis report.

Plain numpy/scipy; it knows nothing of sensors, filters or ROS.

May import: roll_predictor.ranges
"""
