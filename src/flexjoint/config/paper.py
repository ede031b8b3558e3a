"""The seed paper's numbers, one name each: its robot (Tables 1-3, with the errata of docs/errata.md and
docs/model.md §13), the settings of its study (docs/study.md), and the values this project assumes where the paper
gives none (marked *assumption*).

The general models take some of these as their defaults, and each such field says so in its parameter sheet
(``paper`` or ``assumption`` in the meaning column). The rule (docs/style.md): a general default that is the paper's
value refers to a constant here, under a name that says what it is, and its sheet says whose value it is. Pure
constants: this module imports nothing of flexjoint, so every config module can use it.
"""

import math

# ---------------------------------------------------------------------------------------------- Table 1: the arm
#: point masses at the ends of links 1 and 2 [kg]
M1 = 4.0
M2 = 2.0
#: link lengths [m]
L1 = 0.5
L2 = 0.5

# ------------------------------------------------------------------------------------- Table 2: motor, inverter
#: stator resistance [ohm]
R = 0.68
#: stator inductance L_d = L_q [H] (erratum: printed 44.5e3)
L = 44.5e-3
#: permanent-magnet flux linkage [Wb]
LAMBDA0 = 0.24
#: pole pairs [-]
P = 4.0
#: each phase terminal is switched to -U0 or +U0 [V]
U0 = 120.0

# ---------------------------------------------------------------------------------------------- Table 3: the joint
#: joint stiffness [N m/rad] (the robustness case of the study: STIFFNESS_COMPLIANT)
STIFFNESS = 10000.0
#: the very compliant joint of the study [N m/rad]
STIFFNESS_COMPLIANT = 1000.0
#: motor and gear inertia reflected to the link side [kg m^2]
J = 1.5
#: gear ratio [-]
GAMMA = 40.0
#: motor-side disturbance coefficient, tau_ds = k_omega theta_dot [N m s/rad]
K_OMEGA = 1.0

# ---------------------------------------------------------------------------------------------- assumptions
#: viscous link friction [N m s/rad] (assumption: the paper gives none, docs/model.md §13)
K_V = 1.0
#: Coulomb link friction [N m] (assumption, docs/model.md §13)
K_C = 0.5

# ---------------------------------------------------------------------------------------------- the study
#: simulated time of every run [s]
DURATION = 0.5
#: controller sample time T_s [s] (1 MHz)
SAMPLE_TIME = 1e-6
#: start of the window of the steady-state error metrics [s]
T_STEADY = 0.1
#: link 1's angle in the initial pose [rad]: the planar arm hanging straight down, q = (-pi/2, 0)
Q1_HANGING = -math.pi / 2
