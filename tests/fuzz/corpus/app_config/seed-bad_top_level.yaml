# expect: bad_top_level.yaml: expected a map of settings at the top level
- port
- 8080
