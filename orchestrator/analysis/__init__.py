"""Analysis: the physics of a trajectory: kinematics, the fits of kappa, eta, lambda and alpha,
the statistics behind them, the solver of the sinking equation and a bed core's packing.
"""
