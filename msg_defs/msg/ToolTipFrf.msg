# Tool-tip FRF (receptance) H(f) of the spinning assembly, [m/N].
# H[i][j] = displacement i per force j, with x, y in the spindle frame (docs/design.md).
std_msgs/Header header
string tool_id
float64 spindle_speed_rpm     # [rev/min]
string method                 # "analytical", "exact" or "fem"
float64[] frequency_hz        # shape (n,) [Hz]
float64[] hxx_real            # each array has shape (n,), [m/N]
float64[] hxx_imag
float64[] hxy_real
float64[] hxy_imag
float64[] hyx_real
float64[] hyx_imag
float64[] hyy_real
float64[] hyy_imag
