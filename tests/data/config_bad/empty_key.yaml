# an empty key
"": 1
