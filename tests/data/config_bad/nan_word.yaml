# C spelling of NaN
duration_s: nan
