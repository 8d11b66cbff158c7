# Stability lobe diagram (Budak-Altintas zero-order solution) for one tool, plus the cutting
# conditions it was computed for. Arrays share one length n (one point per lobe sample).
std_msgs/Header header
string tool_id
float64[] spindle_speed_rpm       # [rev/min], shape (n,)
float64[] depth_limit_m           # critical axial depth of cut [m], shape (n,)
float64[] chatter_frequency_hz    # [Hz], shape (n,)
int32[] lobe_index                # lobe number k of each point, shape (n,)
# Cutting conditions used
uint16 teeth
float64 kt                        # tangential cutting force coefficient [N/m^2]
float64 kr                        # radial cutting force coefficient [N/m^2]
float64 radial_depth_m            # radial depth of cut [m]
float64 diameter_m                # tool diameter [m]
string milling                    # "down" or "up"
float64 feed_angle_deg            # feed direction in the x-y plane [deg]
# Which solution the arrays above are (the zero-order one or the delay equation's); the other, when computed, on its own speed grid
string method                     # "zoa" or "sd"
string[] instability              # per point: "hopf", "flip" or "fold" for "sd"; empty for "zoa"
float64[] zoa_spindle_speed_rpm   # the zero-order boundary beside an "sd" one [rev/min], shape (p,)
float64[] zoa_depth_limit_m       # [m], shape (p,)
