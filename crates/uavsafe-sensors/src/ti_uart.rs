//! TI mmWave out-of-box-demo UART stream parser (SDK 1.x/2.x and 3.x).
