# only one document is read
instance: a
---
instance: b
