# Flexibility of soft_pendulum.urdf: physical data only (flexkane's defaults for everything else).
links:
  link1:
    flexural_rigidity: 6.0   # [N·m²]; length, axis (1 m along x) from joint2's origin
    modes: 3                  # per bending direction
  link2:
    flexural_rigidity: 6.0   # [N·m²]
    modes: 3
    length: 1.0               # [m] a leaf link: its neutral axis is given
    axis: [1.0, 0.0, 0.0]
