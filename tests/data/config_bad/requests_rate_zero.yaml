# a rate limit that would refuse every request
requests:
  rate_per_s: 0
