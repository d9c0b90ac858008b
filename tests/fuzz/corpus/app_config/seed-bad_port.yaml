# expect: bad_port.yaml:3: server.port: must be <= 65535, got 70000
server:
  port: 70000
