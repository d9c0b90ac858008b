# expect: bad_log_level.yaml:2: log_level: unknown value "loud" (trace | debug | info | warning | error | off)
log_level: loud
