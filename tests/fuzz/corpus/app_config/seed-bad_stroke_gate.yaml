# expect: stroke.gate_threshold: must be <= 1, got 1.5
stroke:
  gate_threshold: 1.5
