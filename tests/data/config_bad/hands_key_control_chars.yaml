# a key holding CR and a control character: the message shows them escaped, on one line (found by fuzz_config)
hands:
  "tp:er\r\x13x": {}
