/*
 * rtik.h: rtik's wire contract for C and C++ (docs/protocol.md); its layout version
 * is RTIK_LAYOUT_VERSION below.
 *
 * Every payload the controller and its clients exchange over iceoryx2 0.10.0, the
 * enumerations of their uint32_t fields, the limits a Target must keep, the service
 * names and their QoS. Written by hand; shared-types/tests/c_header.rs compiles a
 * program against this header (as C11 and as C++17) and holds every struct's size
 * and alignment, every field's offset, size and type, every enumerator and every
 * constant to the Rust definitions in shared-types/src/. How a C or C++ process
 * opens the services with iceoryx2's bindings: docs/c.md.
 *
 * All payloads are fixed-size, pointer-free, little-endian (the host's), with no
 * padding. Use the iceoryx2 type names below verbatim (RTIK_*_TYPE_NAME; in C++ each
 * struct carries IOX2_TYPE_NAME, which the iceoryx2 C++ bindings read) and a user
 * header of type "()" (iceoryx2's default in C and C++).
 */
#ifndef RTIK_H
#define RTIK_H

#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

/* ---- versions and sizes ------------------------------------------------- */
/* Version of the byte layout of every payload; a receiver refuses another. */
#define RTIK_LAYOUT_VERSION 16u
/* The iceoryx2 version every process must use: services refuse others. */
#define RTIK_ICEORYX2_VERSION "0.10.0"
/* Joint slots in the per-joint arrays; joint_count says how many are used. */
#define RTIK_MAX_JOINTS 16
/* Bytes of Status.model_name and ModelInfo.name (UTF-8, NUL-padded). */
#define RTIK_MODEL_NAME_LEN 32
/* Bytes of each ModelInfo.joint_names entry (UTF-8, NUL-padded). */
#define RTIK_JOINT_NAME_LEN 32

/* ---- Target limits (docs/protocol.md, "Target limits") ------------------- */
#define RTIK_MIN_SPEED 1e-6                  /* smallest non-zero max_speed, length units/s */
#define RTIK_UNIT_QUATERNION_TOLERANCE 1e-6  /* |norm - 1| of a pose goal's quaternion */
#define RTIK_MAX_COORDINATE 1e9              /* largest magnitude of a coordinate or velocity */
#define RTIK_DEFAULT_TIMEOUT_NS 100000000ull /* a twist or jog's timeout_ns when 0 */
#define RTIK_MAX_TIMEOUT_NS 1000000000ull    /* the largest timeout_ns accepted */

/* JointState.valid bits. */
#define RTIK_VALID_POSITION 1u
#define RTIK_VALID_VELOCITY 2u
#define RTIK_VALID_EFFORT 4u

/* ---- iceoryx2 type names (use verbatim) ---------------------------------- */
#define RTIK_TARGET_TYPE_NAME "rtik::Target"
#define RTIK_JOINT_COMMAND_TYPE_NAME "rtik::JointCommand"
#define RTIK_PERCENTILES_TYPE_NAME "rtik::Percentiles"
#define RTIK_STATUS_TYPE_NAME "rtik::Status"
#define RTIK_MODEL_INFO_TYPE_NAME "rtik::ModelInfo"
#define RTIK_JOINT_STATE_TYPE_NAME "rtik::JointState"
/* The user header type name of every rtik service (Rust's unit type). */
#define RTIK_USER_HEADER_TYPE_NAME "()"

/* ---- services: "<instance>/<name>", the instance "rtik" unless told -------- */
#define RTIK_DEFAULT_INSTANCE "rtik"
#define RTIK_SERVICE_TARGET "target"
#define RTIK_SERVICE_HALT "halt"   /* a second copy of every halt and resume, sent after the first */
#define RTIK_SERVICE_COMMAND "command"
#define RTIK_SERVICE_STATUS "status"
#define RTIK_SERVICE_MODEL "model"
#define RTIK_SERVICE_JOINT_STATE "joint_state"
#define RTIK_EVENT_JOINT_STATE_READY "joint_state_ready" /* an event service; event id 0 */

/* QoS: open every service with exactly these (docs/protocol.md, "Services"). Every
 * publish-subscribe service has safe overflow on. */
#define RTIK_SAFE_OVERFLOW 1
#define RTIK_MAX_OBSERVERS 40
#define RTIK_MAX_NODES 48

#define RTIK_TARGET_MAX_PUBLISHERS 4
#define RTIK_TARGET_MAX_SUBSCRIBERS 8
#define RTIK_TARGET_MAX_NODES RTIK_MAX_NODES
#define RTIK_TARGET_SUBSCRIBER_BUFFER 64
#define RTIK_TARGET_HISTORY 0

#define RTIK_HALT_MAX_PUBLISHERS 4
#define RTIK_HALT_MAX_SUBSCRIBERS 8
#define RTIK_HALT_MAX_NODES RTIK_MAX_NODES
#define RTIK_HALT_SUBSCRIBER_BUFFER 16
#define RTIK_HALT_HISTORY 0

#define RTIK_COMMAND_MAX_PUBLISHERS 1
#define RTIK_COMMAND_MAX_SUBSCRIBERS RTIK_MAX_OBSERVERS
#define RTIK_COMMAND_MAX_NODES RTIK_MAX_NODES
#define RTIK_COMMAND_SUBSCRIBER_BUFFER 1024
#define RTIK_COMMAND_HISTORY 0

#define RTIK_STATUS_MAX_PUBLISHERS 1
#define RTIK_STATUS_MAX_SUBSCRIBERS RTIK_MAX_OBSERVERS
#define RTIK_STATUS_MAX_NODES RTIK_MAX_NODES
#define RTIK_STATUS_SUBSCRIBER_BUFFER 16
#define RTIK_STATUS_HISTORY 1

#define RTIK_MODEL_MAX_PUBLISHERS 1
#define RTIK_MODEL_MAX_SUBSCRIBERS RTIK_MAX_OBSERVERS
#define RTIK_MODEL_MAX_NODES RTIK_MAX_NODES
#define RTIK_MODEL_SUBSCRIBER_BUFFER 1
#define RTIK_MODEL_HISTORY 1

#define RTIK_JOINT_STATE_MAX_PUBLISHERS 2
#define RTIK_JOINT_STATE_MAX_SUBSCRIBERS RTIK_MAX_OBSERVERS
#define RTIK_JOINT_STATE_MAX_NODES RTIK_MAX_NODES
#define RTIK_JOINT_STATE_SUBSCRIBER_BUFFER 16
#define RTIK_JOINT_STATE_HISTORY 0

#define RTIK_JOINT_STATE_READY_MAX_NOTIFIERS 2
#define RTIK_JOINT_STATE_READY_MAX_LISTENERS 2
#define RTIK_JOINT_STATE_READY_MAX_NODES RTIK_MAX_NODES

/* ---- enumerations: the values of the payloads' uint32_t fields ------------ */
/* Controller state (docs/protocol.md, "Controller state"), in JointCommand.state, Status.state (a uint32_t). */
typedef enum rtik_state {
    RTIK_STATE_HOLDING = 0,
    RTIK_STATE_TRACKING = 1,
    RTIK_STATE_CONVERGED = 2,
    RTIK_STATE_UNREACHABLE = 3,
    RTIK_STATE_STOPPED = 4,
    RTIK_STATE_HALTING = 5,
    RTIK_STATE_HALTED = 6,
    RTIK_STATE_WAITING = 7,
    RTIK_STATE_FAULT = 8,
} rtik_state;

/* Command kind (docs/protocol.md, "Command kind"), in Target.kind (a uint32_t). */
typedef enum rtik_kind {
    RTIK_KIND_GOAL = 0,
    RTIK_KIND_JOINTS = 1,
    RTIK_KIND_TWIST = 2,
    RTIK_KIND_JOG = 3,
    RTIK_KIND_HALT = 4,
    RTIK_KIND_RESUME = 5,
    RTIK_KIND_OVERRIDE = 6,
    RTIK_KIND_RESET = 7,
} rtik_kind;

/* Task (docs/protocol.md, "Task"), in Target.task (a uint32_t). */
typedef enum rtik_task {
    RTIK_TASK_POSITION = 0,
    RTIK_TASK_POSE = 1,
} rtik_task;

/* Frame (docs/protocol.md, "Frame"), in Target.frame (a uint32_t). */
typedef enum rtik_frame {
    RTIK_FRAME_BASE = 0,
    RTIK_FRAME_TOOL = 1,
} rtik_frame;

/* Mode (docs/protocol.md, "Mode"), in JointCommand.mode, Status.mode (a uint32_t). */
typedef enum rtik_mode {
    RTIK_MODE_IDLE = 0,
    RTIK_MODE_CARTESIAN = 1,
    RTIK_MODE_JOINT = 2,
    RTIK_MODE_TWIST = 3,
    RTIK_MODE_JOG = 4,
} rtik_mode;

/* Slowing (docs/protocol.md, "Slowing"), in JointCommand.slowing, Status.slowing (a uint32_t). */
typedef enum rtik_slowing {
    RTIK_SLOWING_NONE = 0,
    RTIK_SLOWING_LIMIT = 1,
    RTIK_SLOWING_SINGULARITY = 2,
    RTIK_SLOWING_OVERRIDE = 3,
    RTIK_SLOWING_HALT = 4,
    RTIK_SLOWING_TIMEOUT = 5,
    RTIK_SLOWING_COLLISION = 6,
} rtik_slowing;

/* Closest kind (docs/protocol.md, "Closest kind"), in JointCommand.closest_kind, Status.closest_kind (a uint32_t). */
typedef enum rtik_closest_kind {
    RTIK_CLOSEST_NONE = 0,
    RTIK_CLOSEST_SHAPE = 1,
    RTIK_CLOSEST_OBSTACLE = 2,
} rtik_closest_kind;

/* Reject reason (docs/protocol.md, "Reject reason"), in Status.last_reject_reason (a uint32_t). */
typedef enum rtik_reject_reason {
    RTIK_REJECT_NONE = 0,
    RTIK_REJECT_LAYOUT_VERSION = 1,
    RTIK_REJECT_UNKNOWN_TASK = 2,
    RTIK_REJECT_NON_FINITE = 3,
    RTIK_REJECT_NON_UNIT_QUATERNION = 4,
    RTIK_REJECT_OUT_OF_RANGE = 5,
    RTIK_REJECT_BAD_SPEED = 6,
    RTIK_REJECT_UNSUPPORTED_TASK = 7,
    RTIK_REJECT_UNKNOWN_KIND = 8,
    RTIK_REJECT_UNKNOWN_FRAME = 9,
    RTIK_REJECT_JOINT_COUNT = 10,
    RTIK_REJECT_JOINT_LIMIT = 11,
    RTIK_REJECT_BAD_TIMEOUT = 12,
    RTIK_REJECT_BAD_OVERRIDE = 13,
    RTIK_REJECT_HALTED = 14,
    RTIK_REJECT_FAULTED = 15,
    RTIK_REJECT_NO_STATE = 16,
    RTIK_REJECT_NO_SEQUENCE = 17,
    RTIK_REJECT_CANNOT_STOP = 18,
    RTIK_REJECT_UNREACHABLE = 19,
} rtik_reject_reason;

/* Feedback (docs/protocol.md, "Feedback"), in Status.feedback (a uint32_t). */
typedef enum rtik_feedback {
    RTIK_FEEDBACK_NONE = 0,
    RTIK_FEEDBACK_STATE = 1,
} rtik_feedback;

/* Clock (docs/protocol.md, "Clock"), in Status.clock (a uint32_t). */
typedef enum rtik_clock {
    RTIK_CLOCK_OWN = 0,
    RTIK_CLOCK_ROBOT = 1,
} rtik_clock;

/* Fault reason (docs/protocol.md, "Fault reason"), in Status.fault_reason (a uint32_t). */
typedef enum rtik_fault_reason {
    RTIK_FAULT_NONE = 0,
    RTIK_FAULT_NO_STATE = 1,
    RTIK_FAULT_DELAYED = 2,
    RTIK_FAULT_DROPPED = 3,
    RTIK_FAULT_FROZEN = 4,
    RTIK_FAULT_STAMP_BACKWARDS = 5,
    RTIK_FAULT_NON_FINITE = 6,
    RTIK_FAULT_OUT_OF_LIMITS = 7,
    RTIK_FAULT_DIVERGED = 8,
    RTIK_FAULT_STAMP_AHEAD = 9,
    RTIK_FAULT_STALL = 10,
    RTIK_FAULT_CANNOT_STOP = 11,
} rtik_fault_reason;

/* Joint kind (docs/protocol.md, "Joint kind"), in ModelInfo.kinds (a uint32_t). */
typedef enum rtik_joint_kind {
    RTIK_JOINT_KIND_REVOLUTE = 0,
    RTIK_JOINT_KIND_PRISMATIC = 1,
} rtik_joint_kind;

/* ---- payloads ------------------------------------------------------------ */
/* rtik::Target, 304 bytes, alignment 8 (docs/protocol.md, "Target"). */
typedef struct rtik_target {
#ifdef __cplusplus
    /* the iceoryx2 C++ bindings read the payload's type name from here */
    static constexpr const char* IOX2_TYPE_NAME = RTIK_TARGET_TYPE_NAME;
#endif
    uint32_t layout_version;                 /* must be RTIK_LAYOUT_VERSION or the target is rejected */
    uint32_t task;                           /* goal and twist: a task (below): 0 = position, 1 = pose (position and orientation) */
    uint64_t sequence;                       /* the sender's number, echoed in every command serving it; from 1 (0 means "none" in ... */
    uint64_t send_time_ns;                   /* CLOCK_MONOTONIC at (intended) send time */
    double position[3];                      /* goal: tip position x, y, z in the model's base frame and length unit */
    double orientation[4];                   /* goal: unit quaternion w, x, y, z (pose task; ignored for position) */
    double max_speed;                        /* goal: Cartesian speed cap toward this goal, units/s; 0 = the controller's, otherwise ... */
    uint32_t kind;                           /* what is asked: a command kind (below) */
    uint32_t frame;                          /* twist: the frame (below) twist is given in */
    uint32_t joint_count;                    /* joints and jog: entries of joints used; must be the model's joint count */
    uint32_t reserved;                       /* 0 */
    double joints[RTIK_MAX_JOINTS];          /* joints: the joint posture to go to (within the model's limits); jog: joint velocities ... */
    double twist[6];                         /* twist: tip linear velocity x, y, z (length units/s) then angular velocity x, y, z ... */
    uint64_t timeout_ns;                     /* twist and jog: when no newer twist or jog comes this long after this one, the arm ... */
    double speed_override;                   /* override: the factor every motion's speed is scaled by, 0 to 1 */
    uint64_t client_id;                      /* who sent it: a number the sender picks, the same for all its targets (0 = not said); ... */
} rtik_target;

/* rtik::JointCommand, 568 bytes, alignment 8 (docs/protocol.md, "JointCommand"). */
typedef struct rtik_joint_command {
#ifdef __cplusplus
    /* the iceoryx2 C++ bindings read the payload's type name from here */
    static constexpr const char* IOX2_TYPE_NAME = RTIK_JOINT_COMMAND_TYPE_NAME;
#endif
    uint32_t layout_version;                 /* must be RTIK_LAYOUT_VERSION */
    uint32_t state;                          /* controller state (below) */
    uint64_t tick;                           /* tick number from 0; ticks skipped after an overrun are not numbered */
    uint64_t deadline_ns;                    /* the tick's absolute deadline, CLOCK_MONOTONIC */
    uint64_t publish_ns;                     /* CLOCK_MONOTONIC just before publishing */
    uint64_t target_sequence;                /* sequence of the target served (0 = none yet) */
    uint64_t target_send_ns;                 /* that target's send_time_ns */
    uint32_t joint_count;                    /* joints used in q, qdot and qddot */
    uint32_t reserved;                       /* 0 */
    double q[RTIK_MAX_JOINTS];               /* joint positions, rad (length units for prismatic joints) */
    double qdot[RTIK_MAX_JOINTS];            /* joint velocities of the commanded state, per second */
    double position_error;                   /* distance from the tip to the served target's position, length units (0 before the ... */
    double orientation_error;                /* angle of the rotation from the tip's orientation to the served target's, radians, 0 to ... */
    double sigma_min;                        /* smallest singular value of the task Jacobian at q */
    double tip[3];                           /* tip position at q */
    double qddot[RTIK_MAX_JOINTS];           /* joint accelerations of the commanded state, per second squared */
    uint64_t trajectory_time_ns;             /* first + (tick + 1) x period, first = tick 0's deadline: with no overrun, deadline_ns + one period */
    uint32_t mode;                           /* the kind of motion served: a mode (below) */
    uint32_t slowing;                        /* why the arm moves slower than asked this tick (below) */
    double speed_override;                   /* the speed override in force this tick, 0 to 1 */
    uint64_t wake_ns;                        /* CLOCK_MONOTONIC once the tick had taken its joint states: the core's time */
    uint64_t targets_taken;                  /* targets taken from I/target since start (valid or not), this tick's included */
    uint64_t states_taken;                   /* joint states taken from I/joint_state since start, this tick's included */
    uint64_t target_client_id;               /* client_id of the target served (0 = none yet, or not said) */
    double closest_distance;                 /* signed distance of the closest pair at q, length units (< 0: a contact's depth; 0 with closest_kind none) */
    uint32_t closest_shape;                  /* the arm's shape of that pair (index into the model's collision shapes) */
    uint32_t closest_other;                  /* the other: a shape's or an obstacle's index, by closest_kind */
    uint32_t closest_kind;                   /* rtik_closest_kind */
    uint32_t reserved_closest;               /* 0 */
} rtik_joint_command;

/* rtik::Percentiles, 32 bytes, alignment 8 (docs/protocol.md, "Percentiles"). */
typedef struct rtik_percentiles {
#ifdef __cplusplus
    /* the iceoryx2 C++ bindings read the payload's type name from here */
    static constexpr const char* IOX2_TYPE_NAME = RTIK_PERCENTILES_TYPE_NAME;
#endif
    uint64_t p50_ns;                         /* median, ns */
    uint64_t p99_ns;                         /* 99th percentile, ns */
    uint64_t p999_ns;                        /* 99.9th percentile, ns */
    uint64_t max_ns;                         /* maximum, ns */
} rtik_percentiles;

/* rtik::Status, 536 bytes, alignment 8 (docs/protocol.md, "Status"). */
typedef struct rtik_status {
#ifdef __cplusplus
    /* the iceoryx2 C++ bindings read the payload's type name from here */
    static constexpr const char* IOX2_TYPE_NAME = RTIK_STATUS_TYPE_NAME;
#endif
    uint32_t layout_version;                 /* must be RTIK_LAYOUT_VERSION */
    uint32_t state;                          /* controller state (below) */
    uint32_t pid;                            /* the controller's process id */
    uint32_t joint_count;                    /* joints of the model */
    uint64_t sequence;                       /* status number from 0 */
    uint64_t time_ns;                        /* CLOCK_MONOTONIC when written */
    double rate_hz;                          /* configured loop rate */
    uint64_t ticks;                          /* ticks run */
    uint64_t overruns;                       /* ticks whose work ran past the next deadline */
    uint64_t targets_received;               /* targets taken from the service */
    uint64_t targets_rejected;               /* targets refused */
    uint64_t targets_superseded;             /* targets replaced before a tick served them */
    uint32_t last_reject_reason;             /* reject reason (below) of the last refused target */
    uint32_t stale;                          /* 1 = no valid target for longer than the stale time (the arm holds) */
    uint64_t target_sequence;                /* sequence of the target served (0 = none) */
    rtik_percentiles lateness;               /* wake-up lateness (wake minus deadline) since start */
    rtik_percentiles lateness_interval;      /* the same over the last status interval */
    rtik_percentiles compute;                /* tick compute time (wake to the command's publication) since start */
    rtik_percentiles compute_interval;       /* the same over the last status interval */
    uint64_t loop_allocations;               /* heap allocations by rtik code on the loop thread (0 is the guarantee) */
    uint64_t transport_allocations;          /* heap allocations inside iceoryx2 calls on the loop thread */
    uint64_t target_age_ns;                  /* time since the last valid target (2^64-1 = none yet) */
    uint8_t model_name[RTIK_MODEL_NAME_LEN];       /* model name, UTF-8, NUL-padded */
    uint64_t system_allocations;             /* calls into the system allocator from the loop thread since start (0 is the guarantee) */
    uint64_t pool_high_water_bytes;          /* the most bytes of the loop thread's real-time pool in use at once */
    uint32_t mode;                           /* the kind of motion served: a mode (below) */
    uint32_t slowing;                        /* why the arm moves slower than asked (below) */
    double speed_override;                   /* the speed override in force, 0 to 1 */
    double requested_override;               /* the speed override last asked for */
    uint64_t halts;                          /* halts taken since start */
    uint64_t stream_timeouts;                /* twist and jog streams that stopped (their timeout passed) since start */
    uint64_t states_received;                /* joint states taken from I/joint_state since start (valid or not) */
    uint64_t states_rejected;                /* joint states refused: another layout version, another joint count, no position (valid ... */
    uint64_t state_age_ns;                   /* time since the last valid joint state (2^64-1 = none yet) */
    double state_error;                      /* the largest difference over the joints between the last valid joint state's positions ... */
    uint32_t feedback;                       /* where the joint state comes from: a feedback (below) */
    uint32_t clock;                          /* what starts a tick: a clock (below) */
    uint32_t fault_reason;                   /* the last fault's reason (below; none before the first); state says whether it is in force */
    uint32_t reserved;                       /* 0 */
    uint64_t faults;                         /* faults since start: every trip of the watchdog, automatic resyncs included */
    uint64_t resets;                         /* resets since start: reset commands taken and automatic resyncs */
    uint64_t states_missed;                  /* joint-state samples missing since start (gaps in their sequence) */
    uint64_t state_sequence;                 /* the last valid joint state's sequence (0 before the first) */
    uint64_t state_delay_ns;                 /* how old the last valid joint state was when it came: arrival minus its stamp_ns (0 ... */
    uint64_t target_client_id;               /* client_id of the target being served, or last served (0 = none, or not said) */
    uint64_t rejected_client_id;             /* client_id of the last target rejected (0 = none, or not said) */
    uint64_t rejected_sequence;              /* sequence of the last target rejected (0 = none); last_reject_reason says why. A Status ... */
    uint64_t stalls;                         /* the loop's own stalls since start: ticks after a gap longer than the state timeout */
    uint64_t targets_lost;                   /* targets missing by their senders' sequence numbers (client_id 0 excluded) */
    uint64_t halts_recovered;                /* halts and resumes taken from their copy on I/halt (the original was overwritten) */
    uint64_t wakeups_ignored;                /* clock = robot: wake-ups that were not ticks */
    double closest_distance;                 /* the closest pair at the commanded posture, as in rtik_joint_command */
    double stop_distance;                    /* the collision guard's stop distance (0 = guard off) */
    uint64_t collision_stops;                /* times the guard braked the arm short of a contact */
    uint64_t scene_version;                  /* the cell's version: 0 with none, from 1 with each scene taken */
    uint32_t closest_shape;                  /* as in rtik_joint_command */
    uint32_t closest_other;                  /* as in rtik_joint_command */
    uint32_t closest_kind;                   /* rtik_closest_kind */
    uint32_t collision_shapes;               /* collision shapes the guard checks (0 = guard off, or none) */
    uint32_t obstacles;                      /* the cell's obstacles */
    uint32_t reserved_collision;             /* 0 */
} rtik_status;

/* rtik::ModelInfo, 4032 bytes, alignment 8 (docs/protocol.md, "ModelInfo"). */
typedef struct rtik_model_info {
#ifdef __cplusplus
    /* the iceoryx2 C++ bindings read the payload's type name from here */
    static constexpr const char* IOX2_TYPE_NAME = RTIK_MODEL_INFO_TYPE_NAME;
#endif
    uint32_t layout_version;                 /* must equal the layout version */
    uint32_t joint_count;                    /* joints of the model (1 to 16) */
    uint8_t name[RTIK_MODEL_NAME_LEN];             /* model name, UTF-8, NUL-padded */
    uint64_t hash;                           /* FNV-1a of the fields below (see above) */
    double reach;                            /* upper bound on the distance from the base origin to the tip */
    double base[12];                         /* the base frame */
    double tool[12];                         /* the tool frame after the last joint */
    uint8_t joint_names[RTIK_MAX_JOINTS][RTIK_JOINT_NAME_LEN]; /* joint names, UTF-8, NUL-padded */
    uint32_t kinds[RTIK_MAX_JOINTS];         /* joint kind (below) */
    double origins[RTIK_MAX_JOINTS][12];     /* each joint's fixed transform before its motion */
    double axes[RTIK_MAX_JOINTS][3];         /* each joint's unit axis in its own frame */
    double offsets[RTIK_MAX_JOINTS];         /* added to the joint variable before the motion */
    double lower[RTIK_MAX_JOINTS];           /* lower position limits (radians or length units) */
    double upper[RTIK_MAX_JOINTS];           /* upper position limits */
    double max_velocity[RTIK_MAX_JOINTS];    /* velocity limits per second (infinity: none given) */
    double ready[RTIK_MAX_JOINTS];           /* the ready start posture */
    double max_acceleration[RTIK_MAX_JOINTS]; /* acceleration limits per second squared (infinity: none given) */
    double max_jerk[RTIK_MAX_JOINTS];        /* jerk limits per second cubed (infinity: none given) */
    double command_max_velocity[RTIK_MAX_JOINTS]; /* the velocity limits every command keeps: the model's, the controller's default where ... */
    double command_max_acceleration[RTIK_MAX_JOINTS]; /* the acceleration limits commands keep when jerk_limited is 1 */
    double command_max_jerk[RTIK_MAX_JOINTS]; /* the jerk limits commands keep when jerk_limited is 1 */
    uint32_t jerk_limited;                   /* 1: commands keep the acceleration and jerk limits too (always 1 since layout 7; 0 was ... */
    uint32_t reserved;                       /* 0 */
} rtik_model_info;

/* rtik::JointState, 416 bytes, alignment 8 (docs/protocol.md, "JointState"). */
typedef struct rtik_joint_state {
#ifdef __cplusplus
    /* the iceoryx2 C++ bindings read the payload's type name from here */
    static constexpr const char* IOX2_TYPE_NAME = RTIK_JOINT_STATE_TYPE_NAME;
#endif
    uint32_t layout_version;                 /* must be RTIK_LAYOUT_VERSION */
    uint32_t joint_count;                    /* joints used in position, velocity and effort (the model's) */
    uint64_t sequence;                       /* the driver's sample number, from 1, one more per sample */
    uint64_t stamp_ns;                       /* when the driver measured the sample, CLOCK_MONOTONIC */
    uint32_t valid;                          /* which fields hold measurements: 1 = position, 2 = velocity, 4 = effort, ORed */
    uint32_t reserved;                       /* 0 */
    double position[RTIK_MAX_JOINTS];        /* joint positions, rad (length units for prismatic joints) */
    double velocity[RTIK_MAX_JOINTS];        /* joint velocities per second */
    double effort[RTIK_MAX_JOINTS];          /* joint efforts, N m (N for prismatic joints) */
} rtik_joint_state;


/* ---- the sizes, checked by the compiler of every user ---------------------- */
#ifdef __cplusplus
#define RTIK_STATIC_ASSERT(c, m) static_assert(c, m)
#else
#define RTIK_STATIC_ASSERT(c, m) _Static_assert(c, m)
#endif
RTIK_STATIC_ASSERT(sizeof(rtik_target) == 304, "rtik_target: 304 bytes");
RTIK_STATIC_ASSERT(sizeof(rtik_joint_command) == 568, "rtik_joint_command: 568 bytes");
RTIK_STATIC_ASSERT(sizeof(rtik_percentiles) == 32, "rtik_percentiles: 32 bytes");
RTIK_STATIC_ASSERT(sizeof(rtik_status) == 536, "rtik_status: 536 bytes");
RTIK_STATIC_ASSERT(sizeof(rtik_model_info) == 4032, "rtik_model_info: 4032 bytes");
RTIK_STATIC_ASSERT(sizeof(rtik_joint_state) == 416, "rtik_joint_state: 416 bytes");

#ifdef __cplusplus
} /* extern "C" */
#endif

#endif /* RTIK_H */
