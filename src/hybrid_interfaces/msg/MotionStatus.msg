# State of the motion a driver executes, published by epos2_driver on ~/motion_status
# (reliable, transient local: a late subscriber gets the latest state).
#
# Every status names the trajectory it is about (trajectory_seq, trajectory_stamp) and the one
# the drives execute at the time (active_seq), so that a status about one trajectory is never
# read as the state of another: e.g. a REJECTED for trajectory 5 while trajectory 4 keeps
# moving has trajectory_seq 5, active_seq 4 and a reason ending "still executing trajectory 4".
# The topic keeps the latest status only; a client waiting for trajectory N is done when a
# status has trajectory_seq N in a final state (FINISHED, FAULT, REJECTED, HALTED, REPLACED), or
# trajectory_seq > N with active_seq != N (a newer trajectory took over).

uint8 IDLE=0        # no motion; ready for a trajectory (when the node is active)
uint8 MOVING=1      # trajectory_seq is being streamed to the drives
uint8 FINISHED=2    # trajectory_seq ended normally (drives at rest, ready for the next one)
uint8 FAULT=3       # motion stopped: every drive halted; reason and node_id say why
uint8 REJECTED=4    # trajectory_seq was refused before any of its frames was sent; reason says
                    # why; active_seq (if not 0) goes on moving
uint8 HALTED=5      # motion stopped on request (~/halt, deactivate, shutdown)
uint8 REPLACED=6    # trajectory_seq was superseded by a newer trajectory (active_seq) from the
                    # splice point on; reason says when

std_msgs/Header header
uint8 state
# Human-readable reason (empty while MOVING / IDLE / FINISHED).
string reason
# CANopen node id of the drive concerned, 0 when none (or several) is.
uint8 node_id
# Joint of that drive, empty when none.
string joint
# PVT knots (records per drive, end record excluded) of trajectory_seq after resampling, and
# how many the drives have been sent. A trajectory spliced into a running one does not count
# its first knot (the replaced trajectory's last record).
uint32 points_total
uint32 points_sent
# The trajectory this status is about: the driver's number of it (1, 2, ... for every
# trajectory received on ~/joint_trajectory since the process started, accepted or not), and
# its header.stamp as received. 0 and a zero stamp: none (IDLE after configure, a halt without
# motion).
uint32 trajectory_seq
builtin_interfaces/Time trajectory_stamp
# The trajectory the drives execute now, 0 when none.
uint32 active_seq
# Per joint (in /joint_states order): the largest distance between the drives' interpolation
# of the PVT knots and the trajectory's curve through its points, m or rad. Empty when the
# status is about no planned trajectory.
float64[] resampling_error
# How long after the time trajectory_stamp asks for (its receipt when the stamp is zero) the
# drives started the trajectory, s; 0 while not started, when on time, and for a trajectory
# spliced into a running one. A client that compares the drives with the trajectory's time
# (the trajectory server's feedback) counts that time from trajectory_stamp + start_late.
float64 start_late
