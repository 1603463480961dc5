"""The table: its plane fitted to a frame's depth, the fits of a seen object's points against
it, and the refinement of the network's estimates that stand, lie or turn over on it."""
