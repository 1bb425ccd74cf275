/* ---- The C API of the netmpc-capi staticlib (docs/deploy.md, "The C API") ----
 *
 * The library holds one design (the design.rs exported with this header, compiled in),
 * one controller and one actuator, in static storage: no heap, ever. Every function
 * returns a netmpc_status; it checks its pointers and lengths first and never panics or
 * reads out of bounds. The functions are not reentrant: a call made while another one
 * runs (an interrupt, a second thread) returns NETMPC_ERR_BUSY and changes nothing.
 * Packets are unauthenticated (no MAC in the staticlib). */

#ifdef __cplusplus
extern "C" {
#endif

typedef int32_t netmpc_status;
enum {
    NETMPC_OK = 0,
    NETMPC_ERR_NULL = 1,             /* a required pointer is NULL */
    NETMPC_ERR_LENGTH = 2,           /* a buffer is too short, or a dimension is wrong */
    NETMPC_ERR_NOT_INITIALISED = 3,  /* netmpc_init / netmpc_*_init not called (or failed) */
    NETMPC_ERR_BUSY = 4,             /* called while another call runs */
    NETMPC_ERR_DESIGN_HASH = 5,      /* header and library come from different exports */
    NETMPC_ERR_DESIGN = 6,           /* the compiled-in design does not build */
    NETMPC_ERR_SETTINGS = 7,         /* a settings field is out of range */
    NETMPC_ERR_VALUE = 8,            /* a state is not finite */
    NETMPC_ERR_ENCODE = 9            /* a value does not fit the wire format */
};

/* One received datagram: data[0 .. len). data may be NULL only when len == 0. */
typedef struct netmpc_datagram {
    const uint8_t *data;
    size_t len;
} netmpc_datagram;

enum { NETMPC_COMPENSATION_NONE = 0, NETMPC_COMPENSATION_PREDICT = 1 };
enum { NETMPC_WIRE_F32 = 0, NETMPC_WIRE_F64 = 1 };
enum { NETMPC_OLDER_PAPER = 0, NETMPC_OLDER_IGNORE = 1 };

/* Controller settings; netmpc_controller_settings_default gives the core's defaults. */
typedef struct netmpc_controller_settings {
    uint32_t compensation;   /* NETMPC_COMPENSATION_NONE (default: the paper's scheme) */
    uint32_t wire;           /* width of the command values sent, NETMPC_WIRE_F32 (default) */
    uint32_t older_arrivals; /* NETMPC_OLDER_PAPER (default) */
    uint32_t send_seq;       /* 1 (default): the issue time goes in the header sequence */
    int64_t playback_delay;  /* predictive mode: the actuator's fixed playback d (default 1);
                                -1: it applies on arrival (the last lag seen is assumed) */
} netmpc_controller_settings;

/* Branches (netmpc_controller_result.branch), as in docs/online.md. */
enum {
    NETMPC_BRANCH_1_1_3_1A = 0, NETMPC_BRANCH_1_1_3_1B = 1, NETMPC_BRANCH_1_1_3_2A = 2,
    NETMPC_BRANCH_1_1_3_2B = 3, NETMPC_BRANCH_1_1_3_OUTSIDE = 4, NETMPC_BRANCH_1_2_1_1 = 5,
    NETMPC_BRANCH_1_2_2 = 6, NETMPC_BRANCH_1_2_IDLE = 7, NETMPC_BRANCH_P_FRESH = 8,
    NETMPC_BRANCH_P_PREDICT = 9, NETMPC_BRANCH_P_HOLD = 10
};

/* What one controller sample did. */
typedef struct netmpc_controller_result {
    uint32_t branch;          /* NETMPC_BRANCH_* */
    uint32_t certified;       /* 1: every check of docs/online.md passed */
    uint32_t reasons;         /* bit i set: reason i of the core's Reason list */
    uint32_t has_command;     /* 1: a command was sent, out[0 .. out_len) */
    uint32_t age;             /* information age of the command; UINT32_MAX: none */
    uint32_t issued_at;       /* t (the header sequence when send_seq) */
    uint32_t socp_ran;        /* 1: the SOCP (26)-(27) ran in this sample */
    uint32_t socp_solved;     /* 1: its result was accepted (Solved or AlmostSolved, re-checked against (27)); 0: its fallback was used */
    uint32_t socp_iterations;
    uint32_t reserved;
    size_t out_len;           /* bytes of the command datagram written to out (0: none) */
    netmpc_real u[NETMPC_NU]; /* the command (valid when has_command) */
} netmpc_controller_result;

enum { NETMPC_APPLY_NEWEST = 0, NETMPC_APPLY_PAPER = 1 };

/* Actuator settings; netmpc_actuator_settings_default gives the core's defaults. */
typedef struct netmpc_actuator_settings {
    uint32_t apply;          /* NETMPC_APPLY_NEWEST (default) */
    uint32_t reserved;
    int64_t playback_delay;  /* fixed playback d (0 .. 31), or -1 (default): apply on arrival */
} netmpc_actuator_settings;

enum { NETMPC_ACTUATOR_1_1 = 0, NETMPC_ACTUATOR_1_2 = 1, NETMPC_ACTUATOR_1_2_ZERO = 2 };

/* What one actuator sample did. */
typedef struct netmpc_actuator_result {
    uint32_t branch;          /* NETMPC_ACTUATOR_* */
    uint32_t stored;          /* 1: the applied command became u_{-1}^R */
    uint32_t has_applied_seq; /* 1: applied_seq is the applied command's issue time */
    uint32_t applied_seq;     /* the report the sensor sends back (delay compensation) */
    uint32_t received;        /* command datagrams decoded in this sample */
    uint32_t undecodable;     /* datagrams rejected by the decoder */
} netmpc_actuator_result;

/* Builds the compiled-in design (the P_i are factored here, once). design_hash must be
 * NETMPC_DESIGN_HASH of this header: a library exported from another design is refused. */
netmpc_status netmpc_init(const char *design_hash);

void netmpc_controller_settings_default(netmpc_controller_settings *s);
/* (Re)starts the controller with empty buffers; s == NULL: the defaults. */
netmpc_status netmpc_controller_init(const netmpc_controller_settings *s);
/* One controller sample at time t with the count datagrams that arrived since the previous
 * sample (arrived may be NULL when count == 0): decode, NCS-MPC step, encode the command
 * into out[0 .. out_cap). out_cap < NETMPC_MAX_DATAGRAM is refused (NETMPC_ERR_LENGTH)
 * before the step: the controller state does not change. */
netmpc_status netmpc_controller_step(uint32_t t, const netmpc_datagram *arrived, size_t count,
                                     uint8_t *out, size_t out_cap,
                                     netmpc_controller_result *result);

void netmpc_actuator_settings_default(netmpc_actuator_settings *s);
/* (Re)starts the actuator; s == NULL: the defaults. */
netmpc_status netmpc_actuator_init(const netmpc_actuator_settings *s);
/* One actuator sample: writes the input to apply into u[0 .. NETMPC_NU) (u_len >= NETMPC_NU). */
netmpc_status netmpc_actuator_step(uint32_t t, const netmpc_datagram *arrived, size_t count,
                                   netmpc_real *u, size_t u_len,
                                   netmpc_actuator_result *result);

/* The sensor's packet (x, t) of n = NETMPC_NX finite values, with the applied-input report
 * applied (-1: none), values on the wire as wire (NETMPC_WIRE_*). */
netmpc_status netmpc_sensor_encode(uint32_t t, const netmpc_real *x, size_t n, int64_t applied,
                                   uint32_t wire, uint8_t *out, size_t out_cap,
                                   size_t *out_len);

/* Bytes of the static storage: the design, the controller state, the actuator state. */
size_t netmpc_design_bytes(void);
size_t netmpc_controller_bytes(void);
size_t netmpc_actuator_bytes(void);
/* A constant NUL-terminated description of a status. */
const char *netmpc_status_str(netmpc_status s);

#ifdef __cplusplus
}
#endif
