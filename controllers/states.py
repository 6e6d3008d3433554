"""The names of the plant states the laws feed back (no imports: the registry loads with nothing else)."""

RIGID_NAMES = ("theta_d", "theta_l", "omega_d", "omega_l")  # the two discs' angles and speeds
FRICTION_NAMES = ("z_d", "z_l")  # the LuGre bristle states of the drive and the load
