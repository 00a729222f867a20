# The equal-area circle of the seed paper's Fig. 2: radius 0.94 m (area 2.776 m^2, 0.4 %
# above the 2.2 m x 1.6 m ellipse's 2.765 m^2; the exact equal-area radius is 0.938 m).
/**:  # any node name and namespace (a launch file's namespace:=... included)
  ros__parameters:
    tank:
      section: circle
      diameter: 1.88
      compartment_lengths: [2.36]
      fill: [0.75]
      liquid_density: 1000.0
