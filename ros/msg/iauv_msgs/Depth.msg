# A depth reading of the pressure sensor, as its driver gives it: depth below the surface (m, positive down)
# and the variance of its noise (m^2).
Header header
float64 depth
float64 variance
