//! AEDAT 4.0 streaming reader and writer (owned by the AEDAT4 work; see the module docs once written).
