# zero timeout
avatar:
  command_timeout_ms: 0
