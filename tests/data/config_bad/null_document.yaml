# the null document
~
