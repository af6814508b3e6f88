"""contactopt.verify: certificates through contact (thesis chapters 6 and 7).

``verify.contact`` — Lyapunov, invariance and safety certificates and control design for
ContactSystems without enumerating hybrid modes (chapter 6); ``verify.capture`` — inner
and outer approximations of N-step viable-capture basins of walking models (chapter 7).
Both pose programs of :mod:`contactopt.sos`.
"""
