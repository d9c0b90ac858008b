# expect: bad_section.yaml:2: server: expected a map, got "8080"
server: 8080
