# The chatter detector's judgement of the vibration, published at a fixed rate (chatter_detector).
std_msgs/Header header          # stamp: the end of the judged signal (the VibrationSignal clock)
string state                    # "stable", "chatter" or "unknown" (no speed, no signal, warming up, restarted)
bool chatter                    # state == "chatter"
string kind                     # "hopf" (between tooth harmonics), "flip" (at a half-harmonic) or "" (no tone)
float64 chatter_frequency_hz    # the judged tone [Hz] (NaN: none)
float64 severity                # [0, 1): tone RMS / sqrt(tone RMS^2 + forced RMS^2)
string reason                   # why, in words: "growing", "persistent", "decaying", "no tone above the noise floor", ...
float64 state_age_s             # how long the state has held [s, signal time]
string tool_id
uint16 teeth
float64 spindle_speed_rpm       # [rev/min]
float64 tooth_frequency_hz      # teeth * speed / 60 [Hz]
# The evidence behind the judgement (for a learner: the growth is ln|mu| / tau of the SD's multiplier mu)
float64 harmonic_fraction       # frac(chatter_frequency_hz / tooth_frequency_hz): 0.5 at a half-harmonic
float64 growth_rate_per_s       # sigma of the tone's amplitude, e^(sigma t) [1/s] (NaN: not measured)
float64 growth_std_per_s        # its standard error [1/s]
float64 growth_per_period       # exp(sigma / tooth_frequency_hz): the Floquet multiplier's modulus while linear
float64 span_s                  # the time sigma was measured over [s]
float64 snr_db                  # the tone over the noise floor [dB]
float64 tone_amplitude          # [unit]
float64 forced_rms              # the tooth-periodic (forced) vibration's RMS [unit]
float64 amplitude_ratio         # the tone over the forced response at the neighbouring tooth harmonics
string sensor                   # from the VibrationSignal
string unit
float64 sample_rate_hz          # [Hz]
uint32 sequence                 # this event's number since the detector started
