/*
 * epac_defaults.h - the paper's numbers, written once.
 *
 * Tables 1 and 2 of the paper (and eqs. (23), (24) for v_s and k_ba) are the
 * defaults of the firmware's config (epac_config_default_f32), of the SIL
 * plant (sil_plant_params_default, in double precision) and of the Python
 * tools (tools/epac_tools/model.py reads this file).  Change a value here and
 * all three follow.
 *
 * Format (the Python reader relies on it): one `#define EPAC_DEFAULT_<NAME>
 * <decimal literal>` per line, NAME the parameter's --set name in upper case,
 * the value in SI units as a plain double literal (no suffix, no
 * expression).  C code converts with a cast: (float)EPAC_DEFAULT_M.
 */
#ifndef EPAC_DEFAULTS_H
#define EPAC_DEFAULTS_H

/* Table 1: the friction and rigid-body model */
#define EPAC_DEFAULT_M 10.0         /* moving mass m [kg] */
#define EPAC_DEFAULT_SIGMA0 100.0   /* bristle stiffness σ0 [N/m] */
#define EPAC_DEFAULT_SIGMA1 10.0    /* bristle damping σ1 [N s/m] */
#define EPAC_DEFAULT_SIGMA2 0.4     /* viscous coefficient σ2 [N s/m] */
#define EPAC_DEFAULT_FC 50.0        /* Coulomb level f_m [N] */
#define EPAC_DEFAULT_FS 200.0       /* static (break-away) level f_M [N] */
#define EPAC_DEFAULT_VS 0.001       /* Stribeck velocity v_s [m/s]: eq. (23) writes exp(-(1000 v)^2) */
#define EPAC_DEFAULT_KBA 0.7169     /* z_ba / z_ss [-], eq. (24) */

/* Table 2: the gains */
#define EPAC_DEFAULT_L1 13.96       /* observer gain L(1) [1/s] */
#define EPAC_DEFAULT_L2 0.6667      /* observer gain L(2) [-] */
#define EPAC_DEFAULT_K 100.0        /* velocity error gain k [1/s] */
#define EPAC_DEFAULT_KO 10.0        /* observer injection gain k_o [-] */
#define EPAC_DEFAULT_GAMMA 0.1      /* adaptation gain γ [s/m^2] */

/* Project choice: the PI mode's integral gain (firmware/include/epac/epac_pi.h) */
#define EPAC_DEFAULT_KI 9794.0     /* PI integral gain k_i [1/s^2]: phase margin 45 deg at k = 100 1/s, dt = 1 ms, T_d = dt (epac-gains pi) */

/* Project choices (docs/firmware.md, "Equations" and "The k_o sign") */
#define EPAC_DEFAULT_ALPHA_HAT0 0.0 /* α̂ after reset [-] */
#define EPAC_DEFAULT_KO_SIGN 1.0    /* +1: the sign the paper's error equation needs; -1 as printed */
#define EPAC_DEFAULT_FORCE_MAX 500.0 /* force limit [N]; 0 = none, the paper's idealised actuator */
#define EPAC_DEFAULT_V_MAX 2.0      /* velocity limit [m/s]; 0 = none, as in the paper */

/* The drive's settings */
#define EPAC_DEFAULT_NODE_ID 1.0        /* CAN node id [-] */
#define EPAC_DEFAULT_WATCHDOG_MS 100.0  /* SetVelocity watchdog [ms], 0 = off */
#define EPAC_DEFAULT_HEARTBEAT_MS 100.0 /* heartbeat period [ms] */
#define EPAC_DEFAULT_TELEMETRY_HZ 100.0 /* telemetry rate [Hz], 0 = off */
#define EPAC_DEFAULT_A_MAX 20.0         /* set-point acceleration limit [m/s^2]; 0 = none, as in the paper */
#define EPAC_DEFAULT_STOP_CAT 1.0       /* stop category: 1 decelerates to standstill, 0 cuts at once */
#define EPAC_DEFAULT_POS_MIN 0.0        /* travel limit [m]; off while pos_min >= pos_max */
#define EPAC_DEFAULT_POS_MAX 0.0        /* travel limit [m] */

/* The board's settings: the STM32F405 board's encoder and amplifier (docs/stm32f405.md "The board") */
#define EPAC_DEFAULT_ENC_RES 1.0e-6     /* encoder resolution [m/count] */
#define EPAC_DEFAULT_ENC_DIR 1.0        /* encoder direction [-]: +1 counts up with positive force */
#define EPAC_DEFAULT_AMP_N_PER_V 1212.121212 /* amplifier scale [N/V]: 2000 N per 1.65 V at the DAC */
#define EPAC_DEFAULT_AMP_OFFSET_V 1.65  /* output voltage for 0 N [V] */
#define EPAC_DEFAULT_ENABLE_ACTIVE_HIGH 1.0 /* amplifier enable polarity [-]: 1 active high, 0 active low */

/* Project choices: the robust mode's tuning (firmware/include/epac/epac_robust.h,
 * docs/robust-mode.md), measured on the paper's plant and a ±30 % Monte Carlo */
#define EPAC_DEFAULT_ROB_VEL_AVG 2.0  /* 2: as the port's encoder says (epac_hal_encoder_velocity_is_mean); 0: v is a sample; 1: the mean over the period (count difference) */
#define EPAC_DEFAULT_ROB_LO 50.0      /* velocity predictor gain l_o [1/s] */
#define EPAC_DEFAULT_ROB_GM 0.02      /* adaptation gain of m [1/(N m)] */
#define EPAC_DEFAULT_ROB_GSIGMA0 0.5  /* adaptation gain of sigma0 [1/(N m)] */
#define EPAC_DEFAULT_ROB_GFC 1.0      /* adaptation gain of f_m [1/(N m)] */
#define EPAC_DEFAULT_ROB_GSIGMA1 0.6  /* adaptation gain of sigma1 [1/(N m)] */
#define EPAC_DEFAULT_ROB_GSIGMA2 1.0  /* adaptation gain of sigma2 [1/(N m)] */
#define EPAC_DEFAULT_ROB_PMIN 0.5     /* projection box, lower end relative to the model [-] */
#define EPAC_DEFAULT_ROB_PMAX 2.0     /* projection box, upper end relative to the model [-] */
#define EPAC_DEFAULT_ROB_VON 0.01     /* adapt only while |v| >= 0.01 m/s = 10 v_s (Stribeck bump e^-100) */

#endif /* EPAC_DEFAULTS_H */
