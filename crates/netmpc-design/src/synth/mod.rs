//! Offline synthesis (paper Section 3): SDP modelling over Clarabel, terminal laws, sequences, conditions (21)-(24), T_sup.
