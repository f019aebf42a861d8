"""Figures a control engineer reads beside the paper's: sliding variables, estimation errors, and the lumped
torque the EKF's disturbance estimates z_hat should approach."""
