"""Array bundles (namedtuples, numba-typed) and index constants shared by the kernels.

Kernels receive these bundles; every field is a contiguous numpy array. ``IV`` is the int64
engine counter vector, ``FP`` the float64 parameter vector (indices below).
"""

from collections import namedtuple

# int64 counters/state vector `iv`
IV_STEP = 0  # steps completed
IV_NPAIRS = 1  # disc-disc pairs in the neighbour list
IV_NWC = 2  # disc-wall pairs in the neighbour list
IV_NCRACK = 3  # crack rows in the crack buffer
IV_NTAP = 4  # rows in the tap buffer
IV_NACT = 5  # active tap entries
IV_CRACKS_TOTAL = 6  # global crack counter (global id of the next crack)
IV_STATUS = 7  # status of the last block
IV_BAD_DISC = 8  # disc that went NaN/runaway
IV_BAD_STEP = 9  # step at which it happened
IV_REBUILDS = 10  # neighbour rebuilds so far
IV_PHASE = 11  # step IV_STEP+1: 0 not begun, 1 motion done, 2 force pass done (cracks pending)
IV_PARITY = 12  # row of the double-buffered history holding the current values
IV_NEED = 13  # capacity asked for by a NEED_* status
IV_TAPS_ON = 14  # 1: record AE taps
IV_WMAX = 15  # W_max [steps]
IV_GROW_LEFT = 16  # steps of radius growth left (D.dr per step; kernels/quasistatic.py)
IV_SERVO = 17  # 1: the wall stress servo runs after each force pass (W.sv_*)
IV_NSLOT = 18  # tapped bodies (body-tap slots in use)
IV_NBTAP = 19  # rows in the body-tap buffer
IV_NEED_U = 20  # body-tap rows asked for by a NEED_TAPS status
IV_TAP_RULE = 21  # body taps last: 0 W_max after each crack; 1 while the crack's group needs them
IV_TAP_CLUSTER = 22  # grouping rule of IV_TAP_RULE = 1: 0 shared body, 1 contact, 2 distance
IV_NGROUP = 23  # live tap groups (IV_TAP_RULE = 1)
IV_SIZE = 24

#: values of iv[IV_TAP_RULE] and iv[IV_TAP_CLUSTER]
TAP_WINDOW_MAX = 0
TAP_EVENT = 1
TAP_CLUSTER_RULES = ("shared_disc", "contact", "distance")

# float64 parameters `fp`
FP_DT = 0
FP_ALPHA = 1
FP_SKIN = 2
FP_GX = 3
FP_GY = 4
FP_VMAX = 5
FP_DRMAX = 6  # largest radius increment per step of the growth [m]
FP_GROWN = 7  # radius growth since the last neighbour rebuild [m]
FP_TAP_RADII = 8  # distance grouping of the body taps: multiple of the larger source radius [1]
FP_SIZE = 9

# status codes
ST_OK = 0
ST_BUFFERS_FULL = 1  # drain/grow crack+tap buffers, then continue (returned before a step)
ST_NEED_PAIRS = 2  # grow the pair arrays to iv[IV_NEED], then continue
ST_NEED_WALLC = 3  # grow the disc-wall arrays to iv[IV_NEED], then continue
ST_NEED_TAPS = 4  # grow crack/active capacity (mid-step), then resume after the force pass
ST_RUNAWAY = 5  # NaN or velocity above vmax: iv[IV_BAD_DISC], iv[IV_BAD_STEP]

NCHUNK = 64  # fixed work split (independent of the thread count: determinism)

Discs = namedtuple("Discs", "x y th vx vy om r m inertia mat clump fx fy tq xref yref dr")
Clumps = namedtuple("Clumps", "x y th vx vy om m inertia ptr mem dx dy")
Walls = namedtuple(
    "Walls", "x0 y0 x1 y1 vx vy active xref yref sv_target sv_gain sv_vmax sv_len sv_nx sv_ny"
)
Pairs = namedtuple("Pairs", "ptr pi pj fs fx fy ti tj in_ptr in_idx live")
WallC = namedtuple("WallC", "ptr d w fs fx fy tq")
Bonds = namedtuple(
    "Bonds",
    "i j cls rbar kn ks ten coh fset fset_tanphi fset_beta h fn fs m state fx fy ti tj brk "
    "adj_ptr adj",
)
Taps = namedtuple(
    "Taps",
    "c_step c_bond c_i c_j c_mode c_x c_y c_fn c_fs c_m "
    "t_crack t_source t_other t_offset t_fx t_fy t_cx t_cy t_rfx t_rfy "
    "a_crack a_source a_other a_step0 a_rfx a_rfy a_pair a_bond "
    "s_body s_until b_slot u_step u_body u_fx u_fy u_mxx u_mxy u_myx u_myy u_x u_y u_nc "
    "b_group b_gnext b_ring b_rnext b_last "
    "g_head g_rhead g_n g_end g_tap g_x0 g_y0 g_x1 g_y1 g_rad "
    "k_dur k_tap k_rad",
)
Classes = namedtuple("Classes", "emod kratio fric")
