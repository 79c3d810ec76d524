# comments only
# nothing
# here
