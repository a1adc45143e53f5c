# What NavSts does not carry: the full 3 x 3 covariances (row-major) of the position (NED) and of the body
# velocity, from the same filter update as the NavSts with the same stamp.
Header header
float64[9] position_covariance
float64[9] velocity_covariance
