# State of the TigerBug gait controller, published on `gait_state` once per control cycle.
std_msgs/Header header

# Active gait: tripod | ripple | wave | free
string gait

uint8 STANCE=0
uint8 SWING=1
# Mode of each leg (index 0 = leg 1): STANCE or SWING.
uint8[6] leg_mode

# Total restrictedness R of each leg (thesis Equation 13); fixed gaits report it too.
float64[6] restrictedness

# Algorithm cycles since the gait started.
uint64 cycle

# Periodic pattern the legs have settled into (tripod, ripple, wave, ...); "" if none yet.
string pattern

# Static stability margin in metres: distance from the centre of mass projection to the
# nearest edge of the support polygon (negative: outside, i.e. statically unstable).
float64 stability_margin

# Controller state: resting | rising | standing | walking | sitting
string state

# Commanded body velocity actually applied this cycle (after limits and ramps), base_link.
float64 vx
float64 vy
float64 wz

# Leg phase within the gait cycle, 0..1 (fixed gaits; NaN for the free gait).
float64[6] phase

# Algorithm cycle at which `pattern` was first recognised (0 if not converged).
uint64 converged_cycle
