# backend options as a list
backend:
  options: [1]
