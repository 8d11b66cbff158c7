# A chunk of a vibration or sound signal: equally spaced samples of one sensor, one or more channels.
# Published by a microphone or accelerometer driver (or a simulation); read by chatter_detector.
std_msgs/Header header          # stamp: the time of samples[0] on the sensor's sample clock; frame_id: where it sits
string sensor                   # "accelerometer", "microphone", "displacement", ... (free text, for the record)
string unit                     # "m/s^2", "g", "Pa", "m", "m/s", ...: the detector ranks tones in displacement by it
float64 sample_rate_hz          # [Hz], constant within a stream
uint16 channels                 # samples are interleaved: samples[i * channels + c], c = 0 .. channels - 1
float32[] samples               # n * channels values [unit]
uint64 first_sample_index       # the index of samples[0] since the sensor started: gaps show as jumps
                                # (0 = not counted: the stamps must then be on the sample clock)
