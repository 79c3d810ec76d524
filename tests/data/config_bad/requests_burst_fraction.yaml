# a burst is a number of requests
requests:
  burst: 2.5
