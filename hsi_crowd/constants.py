"""Physical constants shared by the compiled kernels and the Python layer (one source each)."""

#: [m/s^2] gravitational acceleration, the value compiled into the kernels
G = 9.81
