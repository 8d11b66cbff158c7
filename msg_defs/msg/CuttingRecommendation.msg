# The chatter-free axial depth of cut at the current spindle speed, and the best nearby speed.
std_msgs/Header header
string tool_id
float64 spindle_speed_rpm         # [rev/min]
float64 critical_depth_m          # stability limit at spindle_speed_rpm [m]
float64 recommended_depth_m       # safety_factor * critical_depth_m (capped by flute length) [m]
float64 safety_factor             # in (0, 1]
float64 chatter_frequency_hz      # [Hz]
float64 best_speed_rpm            # speed with the largest stable depth in [speed_min_rpm, speed_max_rpm]
float64 best_speed_depth_m        # critical depth at best_speed_rpm [m]
int32 lobe_index                  # lobe number k at spindle_speed_rpm
float64 feed_angle_deg            # [deg]
float64 speed_min_rpm             # search range for best_speed_rpm [rev/min]
float64 speed_max_rpm
bool depth_capped_by_flute_length # true if recommended_depth_m was limited by the flute length
# Which stability solution answered, and how complete it is
string method                     # "zoa" (zero-order) or "sd" (semi-discretization): the boundary used
string stage                      # "first": from the FRF at this speed only; "full": the whole boundary
bool fragile                      # the limit here rests on a Floquet multiplier within ~0.002 of 1
# Robust recommendation (the deepest cut that stays stable under speed and model uncertainty): recommended_depth_m = safety_factor * robust_critical_depth_m
float64 speed_band                # relative speed band delta of the robust search (0 = off)
float64 robust_critical_depth_m   # smallest limit over spindle_speed_rpm*(1 +- delta) and the parameter band [m]
float64 robust_best_speed_rpm     # speed that maximizes the robust depth [rev/min]
float64 robust_best_speed_depth_m # robust critical depth at robust_best_speed_rpm [m]
string limited_by                 # "plain", "speed band", "parameter band" or "chatter heard": what set it
