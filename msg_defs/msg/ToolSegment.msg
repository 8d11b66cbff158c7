# One cylindrical segment of a tool, from the holder out to the tip. SI units (m).
float64 length           # axial length [m]
float64 outer_diameter   # [m]
float64 inner_diameter   # [m]; 0 for a solid segment
float64 outer_diameter_end  # [m] at the segment's far end, for a taper; 0 = uniform
