# instance names a /dev/shm object
instance: a/b
