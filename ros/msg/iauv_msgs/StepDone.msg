# A simulator's end of one physics step (stamped with the step's time): the stamp of the last reading of
# each sensor it has published so far (zero: none yet). ROS orders messages within a topic, not across
# topics; a reader that has received a reading that recent of each sensor knows it has the whole step. A
# vehicle publishes none.
Header header
time last_dvl
time last_ahrs
time last_depth
time last_gps
