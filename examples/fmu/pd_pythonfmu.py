"""The packaged PD pitch controller as an FMI 2.0 FMU built with pythonfmu (tests/fmus.py).

    theta_cmd = theta_law + clip(-(kp phi + kd phi'), +-limit_rad), slew-limited to slew_radps
"""

from pythonfmu import Fmi2Causality, Fmi2Slave, Fmi2Variability, Real


class PdController(Fmi2Slave):
    """θ_cmd from the state's t, φ, φ' and the swashplate law, computed in doStep."""

    description = "the packaged PD pitch controller of blade_rig_sim, in Python"

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.t = self.phi = self.phi_dot = self.theta_law = self.theta_cmd = 0.0
        self.kp, self.kd, self.limit_rad, self.slew_radps = 0.0, 0.0025, 0.087266462599716477, 50.0
        self.last_t = None
        for name in ("t", "phi", "phi_dot", "theta_law"):
            self.register_variable(Real(name, causality=Fmi2Causality.input,
                                        variability=Fmi2Variability.continuous))
        self.register_variable(Real("theta_cmd", causality=Fmi2Causality.output,
                                    variability=Fmi2Variability.continuous))
        for name in ("kp", "kd", "limit_rad", "slew_radps"):
            self.register_variable(Real(name, causality=Fmi2Causality.parameter,
                                        variability=Fmi2Variability.fixed))

    def do_step(self, current_time, step_size):
        feedback = -(self.kp * self.phi + self.kd * self.phi_dot)
        cmd = self.theta_law + max(-self.limit_rad, min(self.limit_rad, feedback))
        if self.last_t is not None and self.t > self.last_t:
            step = self.slew_radps * (self.t - self.last_t)
            cmd = max(self.theta_cmd - step, min(self.theta_cmd + step, cmd))
        self.theta_cmd, self.last_t = cmd, self.t
        return True
