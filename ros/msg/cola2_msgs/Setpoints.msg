Header header
float64[] setpoints
