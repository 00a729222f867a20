# The seed paper's simulation tank (Yu et al., section 3): elliptical section 2.4 m x 1.8 m
# (full axes).  The paper gives no tank length; 2.36 m makes its 4000 kg of liquid a 50 %
# (volume) fill of water, the middle of its 20-90 % range.
/**:  # any node name and namespace (a launch file's namespace:=... included)
  ros__parameters:
    tank:
      section: ellipse
      width: 2.4                  # m
      height: 1.8                 # m
      compartment_lengths: [2.36] # m, front to rear
      fill: [0.5]                 # volume fraction per compartment
      liquid_density: 1000.0      # kg/m^3, water
