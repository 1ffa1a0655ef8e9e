# The simulator (issue: ODE multi-Mecanum simulator) lands here.
