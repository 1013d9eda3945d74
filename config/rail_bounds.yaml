# What a rail profile may look like (vertical, each rail; SI units): every stream sample the
# simulator takes is checked against these (railvib_ros.track.plausibility); a chunk beyond
# them is refused (verdict implausible_rail), counted and bridged like any dropped chunk. The
# bounds cover the spectra and defects this package models, with margin:
max_height_m: 0.5          # FRA class 1 over 1.524-304.8 m: RMS ~40 mm, peaks ~0.2 m
max_slope: 0.2             # the paper's condition 1 (0.2 mm peaks at 2 cm wavelength): 0.063
max_curvature_per_m: 100.0 # the same corrugation: 20 1/m; a preset's dipped joint sampled at
                           # 10 kHz and 22 m/s: 0.006 rad over 2.2 mm, 2.7 1/m
