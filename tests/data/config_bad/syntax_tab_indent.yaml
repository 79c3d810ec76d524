# tab used for indentation
operator:
	feedback_gain: 2.0
