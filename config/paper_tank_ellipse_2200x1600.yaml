# The seed paper's Fig. 2 tank (Yu et al., section 2.1): elliptical section 2.2 m x 1.6 m
# (full axes; the paper writes a = 2.2, b = 1.6).  Length and fill are ours (the paper gives
# neither): the same 2.36 m as the simulation tank, filled to the middle of Fig. 2's range.
/**:  # any node name and namespace (a launch file's namespace:=... included)
  ros__parameters:
    tank:
      section: ellipse
      width: 2.2
      height: 1.6
      compartment_lengths: [2.36]
      fill: [0.75]
      liquid_density: 1000.0
