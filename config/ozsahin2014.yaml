# The spindle-holder-tool assembly of Özşahin, Özgüven & Budak (2014), Computers & Structures 144:119-126,
# Table 1 (geometry), Table 2 (bearings), §3 (material) and Table 4 / §3.3 (the modified tool, here T2).
# SI units: m, kg/m^3, Pa, N/m, N*s/m. z runs from the spindle's rear end (z = 0) to the tool tip.
#
# Assumptions (the paper does not give them; see docs/model.md):
# - Spindle bore: none given, so every segment is solid (inner_diameter 0).
# - Bearing positions: Fig. 4, which shows them, is missing from the text. Bearings seat against
#   shoulders. The rear bearing sits at z = 0.025 m, the step from the 65 mm drive stub onto the first
#   100 mm journal (segment 2). The front bearing sits at z = 0.460 m, the nose-side end of the long
#   90 mm body (segment 6), where the shaft steps down to 70 mm: the last shoulder before the nose, which
#   keeps the overhang short (0.127 m of spindle nose + holder + tool) and the span long (0.435 m), as a
#   machine-tool spindle is designed. Both are data: move them here, not in code.
# - Bearings: Table 2 gives the same values front and rear; no rotational stiffness, no cross terms.
# - Flutes: not in the paper; 2 for both tools. flute_length: the tip segment (the cutting part).
name: ozsahin2014
material: {density: 7860.0, youngs_modulus: 2.0e11, poisson_ratio: 0.3, loss_factor: 0.06}
spindle:
  segments:            # rear end (z = 0) toward the nose; Table 1, mm -> m
    - {length: 0.025,  outer_diameter: 0.065, inner_diameter: 0.0}   # 1   z 0.000-0.025
    - {length: 0.115,  outer_diameter: 0.100, inner_diameter: 0.0}   # 2   z 0.025-0.140 rear journal
    - {length: 0.057,  outer_diameter: 0.120, inner_diameter: 0.0}   # 3   z 0.140-0.197
    - {length: 0.013,  outer_diameter: 0.110, inner_diameter: 0.0}   # 4   z 0.197-0.210
    - {length: 0.020,  outer_diameter: 0.100, inner_diameter: 0.0}   # 5   z 0.210-0.230
    - {length: 0.230,  outer_diameter: 0.090, inner_diameter: 0.0}   # 6   z 0.230-0.460
    - {length: 0.030,  outer_diameter: 0.070, inner_diameter: 0.0}   # 7   z 0.460-0.490
    - {length: 0.033,  outer_diameter: 0.060, inner_diameter: 0.0}   # 8   z 0.490-0.523
    - {length: 0.0575, outer_diameter: 0.055, inner_diameter: 0.0}   # 9   z 0.523-0.5805
    - {length: 0.0065, outer_diameter: 0.050, inner_diameter: 0.0}   # 10  z 0.5805-0.587 nose
  bearings:            # Table 2
    - {name: rear,  position: 0.025, kx: 5.5e7, ky: 7.5e7, cx: 10.0, cy: 10.0}
    - {name: front, position: 0.460, kx: 5.5e7, ky: 7.5e7, cx: 10.0, cy: 10.0}
holder:
  segments:            # spindle nose outward; Table 1
    - {length: 0.025, outer_diameter: 0.070, inner_diameter: 0.0}
    - {length: 0.110, outer_diameter: 0.055, inner_diameter: 0.0}
tools:
  - id: T1             # Table 1: segment 2 (55 mm x 22 mm) is the shank, segment 1 (45 mm x 18 mm) the tip
    flutes: 2
    diameter: 0.018
    flute_length: 0.045
    segments:          # holder outward; the last segment ends at the tool tip
      - {length: 0.055, outer_diameter: 0.022, inner_diameter: 0.0}
      - {length: 0.045, outer_diameter: 0.018, inner_diameter: 0.0}
  - id: T2             # §3.3 / Table 4, the modified tool: shank 57 mm x 12 mm, tip 40 mm x 10 mm
    flutes: 2
    diameter: 0.010
    flute_length: 0.040
    segments:
      - {length: 0.057, outer_diameter: 0.012, inner_diameter: 0.0}
      - {length: 0.040, outer_diameter: 0.010, inner_diameter: 0.0}
