float64 north
float64 east
float64 depth
