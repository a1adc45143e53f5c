# A position fix in the navigation frame (NED, m) with the standard deviation of its error per axis (m): a
# GPS fix at the surface (north, east; depth 0 and not used) or the acoustic (USBL) fix the filter starts
# from before the dive (north, east, depth).
Header header
float64 north
float64 east
float64 depth
float64 std
