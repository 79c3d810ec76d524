# a number where a section belongs
operator: 5
