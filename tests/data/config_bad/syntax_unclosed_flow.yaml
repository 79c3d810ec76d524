# flow list never closed
clock: [realtime
