# expect: bad_missing_path.yaml:2: source.path: is required for type dataset
source:
  type: dataset
