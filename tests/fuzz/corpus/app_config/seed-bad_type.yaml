# expect: bad_type.yaml:3: server.port: expected an integer, got "http"
server:
  port: http
