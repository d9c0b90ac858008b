# expect: bad_syntax.yaml:4: YAML syntax error
server:
  port: 8080
 host: [x
