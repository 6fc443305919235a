# Sequence, acquisition time and frame of a stamped message.
uint32 seq
time stamp
string frame_id
