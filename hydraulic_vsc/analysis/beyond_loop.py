"""Section 9's models of structure 2's loop, beside the runs: the linear loop within the boundary layer on the
rig (its phase margin), and the design model's plant advanced between the samples (what the master does not
see)."""
import numpy as np

from ..controller import ControllerParameters, ForceController, hydraulic_stiffness, rate_scale
from ..plant import HydraulicActuator, PlantParameters

NOMINAL = PlantParameters()


def loop(p, k_e, tau, h):
    """(crossover [rad/s], phase margin [deg]) of structure 2's linear loop within the layer on the rig.

    The load moves as v = F'/Z with Z = k_e + d s + m_a s^2 (the spring, damper and mass; k_e alone at low
    frequency), and the valve's flow is late by D = exp(-s h/2)/(1 + tau s): F' = D (lambda_v (k_h/Z) F' + g r)
    - (k_h/Z) F', so F'/r = D g / (1 + (k_h/Z)(1 - lambda_v D)); within the layer r = -(K_sigma/phi + K_s) sigma
    - (K_sigma/phi) K_s (integral of sigma), low-passed by n_f stages of T_f. Linear: the orifices at mid pressure."""
    g, a = rate_scale(p), p.K_sigma / p.phi
    s = 1j * np.logspace(-1, 3.5, 4000)
    D = np.exp(-s * h / 2) / (1 + tau * s)
    k = hydraulic_stiffness(p) / (k_e + NOMINAL.d * s + NOMINAL.m_a * s * s)   # the load's impedance, not k_e
    L = D * g / (1 + k * (1 - p.lambda_v * D)) * (a + p.K_s + a * p.K_s / s) / (s * (1 + p.T_f * s) ** p.n_f)
    i = np.flatnonzero(np.abs(L) >= 1.0)[-1]
    phase = np.degrees(np.unwrap(np.angle(L)))    # from -180 deg at low frequency (two integrators)
    return float(s[i].imag), float(180.0 + phase[i])


def between_samples(controller, stop=3.0, h=0.003, n=30):
    """(frequency [Hz] of F between the samples, its RMS [N]) over the last second of the design model's step
    response: the plant advanced in n pieces of each held step, where the master sees only the samples."""
    plant, law, F = HydraulicActuator(PlantParameters(), valve_dynamics=False), \
        ForceController(ControllerParameters(**controller)), []
    for k in range(int(round(stop / h))):
        o, F_d = plant.outputs, 1000.0 if k * h >= 0.5 else 0.0
        sample = (o["F"], F_d, o["v"], o["p_i"], o["p_o"])
        plant.set_command(law.command(*sample).u)
        law.advance(h, *sample)
        for _ in range(n):
            plant.advance(h / n)
            F.append(plant.outputs["F"])
    last = np.array(F[-int(round(n / h)):])
    last -= last.mean()
    spectrum = np.abs(np.fft.rfft(last * np.hanning(len(last))))
    return float(np.fft.rfftfreq(len(last), h / n)[1 + np.argmax(spectrum[1:])]), float(last.std())
