# expect: bad_unknown_key.yaml:4: server.prot: unknown key
server:
  port: 8080
  prot: 8081
