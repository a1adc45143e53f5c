# The thrusters' drivers: each thruster's name, its fault flag (true: failed) and the setpoint in [-1, 1] the
# vehicle applies now (the last received one while it is fresh, else zero: setpoints expire).
Header header
string[] names
bool[] failed
float64[] setpoints
