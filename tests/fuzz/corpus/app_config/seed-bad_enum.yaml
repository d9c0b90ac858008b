# expect: bad_enum.yaml:3: source.type: unknown value "webcam" (sim | dataset | aravis | video | images | replay)
source:
  type: webcam
