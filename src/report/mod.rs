//! Reports: the paper's tables (P_nm, P, F) and figures, read from the store only.
