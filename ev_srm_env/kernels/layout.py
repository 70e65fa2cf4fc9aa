"""Index layout of the flat float64 arrays the plant kernel reads and writes.

The kernels take plain arrays so that one compiled function serves every preset and, later, a batch
of vehicles with different parameters. These constants are compile-time constants (numba freezes
module globals), which is what they are: a layout, not a setting.

State ``x`` (length ``X_PSI + 2·q``), per vehicle
    X_THETA   rotor position within one rotor pole pitch, 0 = phase 0 unaligned (rad)
    X_OMEGA   motor speed ω_m (rad/s)
    X_TWIST   shaft twist ∫(ω_m − ω_l) dt of eq 9 (rad)
    X_V       vehicle velocity V_XT (m/s)
    X_DIST    distance travelled s (m), signed
    X_TIME    simulated time (s)
    X_PSI+k   flux linkage of phase k (Wb), k = 0 … q−1
    X_PSI+q+k converter mode of phase k (MODE_* in :mod:`ev_srm_env.kernels.converter`)

Command ``c`` (held for one control period)
    C_THETA_ON   turn-on angle (rad), relative to each phase's unaligned position
    C_THETA_OFF  turn-off angle (rad), C_THETA_ON < C_THETA_OFF < C_THETA_ON + period
    C_I_REF      hysteresis current reference (A), ≥ 0
    C_F_LOAD     extra load force on the vehicle (N), ≥ 0, opposing motion like a brake
    C_GRADE      road grade φ (rad), positive uphill
    C_OFFSET     angle shift that delays the excitation (rad): the converter sees θ − offset,
                 like a lagging position sensor (paper §3.2, Table 2)
    C_HOLD       1: speed held, as on a dynamometer: ω_m, V and the shaft twist stay fixed and the
                 rotor turns at ω_m; the electromagnetic work goes to the dynamometer. 0: free.
    C_FAULTS     phase faults as one word Σ_k code_k·4^k (PHASE_* codes below; 0 = all healthy)

Outputs ``y`` (accumulated over one call)
    Y_T_MEAN, Y_T_MIN, Y_T_MAX, Y_T_STD  electromagnetic torque statistics (N·m)
    Y_I_RMS      RMS phase current, mean square over all phases (A)
    Y_I_PEAK     peak phase current (A)
    Y_E_DC       net energy drawn from the DC link (J), negative when regenerating
    Y_E_CU       copper loss (J)
    Y_E_EM       electromagnetic work ∫T_e·ω_m dt (J)
    Y_E_LOSS     mechanical dissipation: rotor and coupling friction, shaft damping, axle drag,
                 rolling resistance, aerodynamic drag, extra load (J)
    Y_E_GRADE    work against gravity ∫m·g·sin φ·V dt (J)
    Y_DIST       distance travelled during the call (m), signed
    Y_V_MEAN     mean vehicle velocity (m/s)
    Y_OMEGA_MEAN mean motor speed (rad/s)
    Y_OVERFLOW   sub-steps in which a phase flux exceeded the current table (linear extrapolation)
    Y_E_DEVICE   conduction loss in the converter's switches and diodes (J); 0 without drops
    Y_E_IRON     iron (core) loss (J); 0 without a core-loss conductance

Trace row (every ``trace_every`` sub-steps): time, θ, ω_m, V, T_e, then i_k (A) and u_k (V).
"""

X_THETA = 0
X_OMEGA = 1
X_TWIST = 2
X_V = 3
X_DIST = 4
X_TIME = 5
X_PSI = 6

C_THETA_ON = 0
C_THETA_OFF = 1
C_I_REF = 2
C_F_LOAD = 3
C_GRADE = 4
C_OFFSET = 5
C_HOLD = 6
C_FAULTS = 7
N_CMD = 8

# Packed parameter vector (see ev_srm_env.plant.pack_params)
P_PHASES = 0
P_PERIOD = 1
P_STROKE = 2
P_R_S = 3
P_J_M = 4
P_B_M = 5
P_U_DC = 6
P_HALF_BAND = 7
P_CHOP_LEVEL = 8
P_GEAR = 9
P_K_C = 10
P_K_SH = 11
P_D_SH = 12
P_MASS = 13
P_K_M = 14
P_R_WHEEL = 15
P_B_A = 16
P_C_0 = 17
P_C_1 = 18
P_AERO = 19
P_V_WIND = 20
P_G = 21
P_MECH_EVERY = 22
P_V_ON = 23       # forward drop of the two switches conducting, 2·V_sw (V)
P_V_FREE = 24     # forward drop of a switch and a diode (freewheeling), V_sw + V_d (V)
P_V_DIODES = 25   # forward drop of the two diodes (returning energy), 2·V_d (V)
P_G_FE = 26       # core-loss conductance G_fe across each phase's magnetising branch (S)
P_INTEGRATOR = 27  # 0: fixed sub-step dt; 1: event-driven (ev_srm_env.kernels.event)
P_DT_MAX = 28     # the event-driven integrator's longest step, its mechanical step (s)
N_PARAMS = 29

Y_T_MEAN = 0
Y_T_MIN = 1
Y_T_MAX = 2
Y_T_STD = 3
Y_I_RMS = 4
Y_I_PEAK = 5
Y_E_DC = 6
Y_E_CU = 7
Y_E_EM = 8
Y_E_LOSS = 9
Y_E_GRADE = 10
Y_DIST = 11
Y_V_MEAN = 12
Y_OMEGA_MEAN = 13
Y_OVERFLOW = 14
Y_E_DEVICE = 15
Y_E_IRON = 16
N_OUT = 17

# Control constants of an env (see ev_srm_env.env.EVSRMEnv._pack_control), fixed per env
K_ON_LO = 0       # θ_on at action −1 (deg)
K_ON_HI = 1       # θ_on at action +1 (deg)
K_OFF = 2         # θ_off in the two-action mode (deg)
K_OFF_LO = 3      # θ_off at action −1 in the three-action mode (deg)
K_OFF_HI = 4      # θ_off at action +1 (deg)
K_N_ACT = 5       # actions: 1 (a torque command), 2 or 3
K_BRAKING = 6     # 1: i_ref from −i_max to i_max (negative brakes); 0: from 0 to i_max
K_I_MAX = 7       # converter current limit (A)
K_PERIOD_DEG = 8  # electrical period (deg)
K_V_SCALE = 9     # observation and reward scale of speed (m/s)
K_OMEGA_SCALE = 10  # observation scale of the motor speed (rad/s)
K_T_SCALE = 11    # observation and reward scale of torque (N·m)
K_W_I_RMS = 12    # reward weight of (i_rms/i_max)²
K_W_RIPPLE = 13   # reward weight of ripple/T_scale
K_W_CHANGE = 14   # reward weight of ‖a − a_prev‖²/4
K_OBS_LIMIT = 15  # observation clip (normalised units)
K_W_ERROR_SQ = 16  # reward weight of ((v_ref − v)/v_scale)²
K_TORQUE = 17     # 1: the action is a torque command served by the servo tables; 0: angles
K_T_CMD_MAX = 18  # torque command (or correction, with a base) at action +1 (N·m)
K_BRAKE_ON = 19   # θ_on of a braking torque command (deg), mirrored like a negative i_ref
K_N_EXTRA = 20    # observation fields between f_load and the previous action: 0, 3 or 5
K_INT_DECAY = 21  # per-step decay of the leaky speed-error integral, exp(−control_dt/τ)
K_CONTROL_DT = 22  # control period (s)
K_A_SCALE = 23    # observation scale of the reference acceleration (m/s²)
# the nominal model's torque feed-forward (kernels.control.feedforward_torque), from the env's
# nominal parameters (not the episode's randomised ones)
K_FF_INERTIA = 24  # J_eq·GR/r: motor torque per vehicle acceleration (N·m per m/s²)
K_FF_VISCOUS = 25  # (b_m + K)·GR/r: motor-side viscous drag (N·m per m/s)
K_FF_LEVER = 26   # r/GR: motor torque per wheel force (m)
K_FF_AXLE = 27    # b_a/r²: axle drag (N per m/s)
K_FF_AERO = 28    # ½ρ·C_D·A_f (kg/m)
K_FF_MG = 29      # m·g (N)
K_FF_C0 = 30      # rolling resistance C_0 (-)
K_FF_C1 = 31      # rolling resistance C_1 (s²/m²)
K_FF_PREVIEW = 32  # the first preview time t_p (s): the reference's slope is taken over it
K_TORQUE_FF = 33  # 1: the torque mode adds the nominal feed-forward torque to the action's
K_TORQUE_KP = 34  # the torque mode adds K_p·(v_ref − v) too (N·m per m/s)
K_W_ACTION_SQ = 35  # reward weight of ‖a‖²/n_act (the action's size: a residual's cost)
K_STROKE = 36     # stroke angle 2π/(N_r·q) (rad): the period of the rotor-angle observation
K_W_ERROR_LOG = 37  # reward weight of ln(1 + |v_ref − v|/ERROR_LOG_SCALE)
K_SA_ALPHA = 38   # the torque mode's shift adaptation: forgetting factor α (0: off)
K_SA_KAPPA = 39   # it turns when the estimated torque gain is below −κ …
K_SA_T_MIN = 40   # … on commands whose filtered square exceeds t_min² (t_min in N·m)
K_TORQUE_KI = 41  # the torque mode adds an integral of K_i·(v_ref − v) too (N·m per m)
# the torque mode's ripple compensation (ev_srm_env.ripple; kernels.control.ripple_deviation)
K_RIPPLE = 42     # 1: the torque wanted is served as T* − δ(φ, ω, T*), the map's deviation
K_RIPPLE_T_MAX = 43  # the largest command the map was fitted on (N·m)
K_RIPPLE_W_MAX = 44  # the largest motor speed it was fitted on (rad/s)
K_RIPPLE_COEF = 45  # its N_RIPPLE_COEF coefficients (N·m per regressor) from here on
# (the map's control period is K_CONTROL_DT: the env refuses a map fitted for another)
RIPPLE_HARMONICS = 4  # stroke harmonics H of the ripple model
N_RIPPLE_COEF = 2 + 6 * RIPPLE_HARMONICS
RIPPLE_OMEGA_S = 60.0  # rad/s: the speed that scales the model's T*·ω term (the motor at 0.6 m/s)
RIPPLE_T_MIN = 0.02  # N·m: commands below this are neither fitted nor compensated
K_STANDSTILL_OFF = K_RIPPLE_COEF + N_RIPPLE_COEF  # 1: the action is 0 at standstill
# (the reference and its previews 0 and |v| < ROLLBACK_SPEED: kernels.control.at_standstill)
N_CONTROL = K_STANDSTILL_OFF + 1

# Episode variables of one vehicle
E_STEP = 0        # control steps taken
E_MAX_STEPS = 1   # steps of the scenario
E_V_FAULT = 2     # over-speed threshold (m/s)
E_DISTANCE = 3    # distance this episode (m)
E_ERR_INT = 4     # leaky integral of the speed error v_ref − v (m): I ← decay·I + dt·e
E_SA_G = 5        # shift adaptation: filtered product of the wanted and delivered torque (N·m²)
E_SA_Q = 6        # filtered square of the wanted torque (N·m²)
E_SA_LAST = 7     # the torque wanted of the last period (N·m)
E_SA_TURNED = 8   # 1 while the base serves through the other window
E_BASE_INT = 9    # the torque mode base's integrator Σ K_i·T_s·(v_ref − v), anti-windup (N·m)
N_EPISODE = 10

# Schedule columns (one row per control step): reference, three previews, disturbances
S_V_REF = 0
S_PREVIEW = 1     # S_PREVIEW + 0, 1, 2
S_F_LOAD = 4
S_OFFSET = 5
S_GRADE = 6
S_ACCEL = 7       # reference acceleration over the next control period (m/s²)
S_FAULTS = 8      # phase-fault word in force (C_FAULTS)
N_SCHEDULE = 9

# Physical action written by a control step
A_THETA_ON = 0    # deg
A_THETA_OFF = 1   # deg
A_I_REF = 2       # A, negative = braking
A_T_CMD = 3       # torque command served (N·m), in the torque mode (0 otherwise)
N_PHYSICAL = 4

# Servo tables of the torque mode (``servo[m, speed, torque]``, see kernels.control.serve_torque)
SV_THETA_ON = 0   # motoring θ_on (deg)
SV_I_REF = 1      # motoring i_ref (A)
SV_BRAKE_I_REF = 2  # braking i_ref magnitude (A)
SV_TORQUE = 3     # motoring torque delivered (N·m)
SV_BRAKE_TORQUE = 4  # braking torque magnitude delivered (N·m)
N_SERVO = 5

# Phase fault codes (two bits per phase of the C_FAULTS word), kernels.converter.faulted_switching
PHASE_HEALTHY = 0
PHASE_OPEN = 1        # both switches open: the diodes return the current, then none flows
PHASE_STUCK_OFF = 2   # one switch stuck open: no +V_dc; freewheel (0) or diodes (−V_dc)
PHASE_STUCK_ON = 3    # one switch stuck closed: no −V_dc; freewheels instead of demagnetising

FAULT_NONE = 0
FAULT_OVERSPEED = 1
FAULT_BACKWARDS = 2
FAULT_PENALTY_STEPS = 200  # a fault costs the worst step reward this many times (or the steps left)

TR_TIME = 0
TR_THETA = 1
TR_OMEGA = 2
TR_V = 3
TR_T_E = 4
TR_PHASE = 5


def state_size(phases: int) -> int:
    """Length of the state vector of a ``phases``-phase machine."""
    return X_PSI + 2 * phases


def trace_width(phases: int) -> int:
    """Columns of a trace row of a ``phases``-phase machine."""
    return TR_PHASE + 2 * phases
