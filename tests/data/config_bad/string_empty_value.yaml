# empty value
instance:
