# neither true nor false
loop_scenario: maybe
