# Foot contact of the six legs, published by virtual_tigerbug on `foot_contacts` (the physics
# backend's touch sensor per foot; a robot with foot switches or force sensors would publish the
# same). Index 0 = leg 1.
# header.stamp: when the contacts were sensed; header.frame_id: base_link.
std_msgs/Header header

# The foot touches the ground: its normal force is above the contact threshold (virtual_tigerbug's
# parameter contact_threshold, N).
bool[6] contact

# Normal force on each foot, N (0 when it does not touch).
float64[6] force
