"""rcube against MuJoCo: the device as an MJCF model (`mjcf`), the loop closure of its open tree
(`closure`), the projection check of the analytic torques (`verify`) and the forward-simulation
check (`simulate`). Needs the `mujoco` package, imported only when a function needs it."""
