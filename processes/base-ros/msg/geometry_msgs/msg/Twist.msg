# Linear (m/s) and angular (rad/s) velocity.
Vector3 linear
Vector3 angular
