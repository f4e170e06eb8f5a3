"""Expert data: OMPL planning, time parameterisation, the tracking expert, recording."""
