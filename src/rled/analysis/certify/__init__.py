"""The certificate: parameter uncertainty, Remark 2, the conditions of Proposition 1, the
check report, and the Lyapunov function of the proof."""
