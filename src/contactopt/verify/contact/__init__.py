"""contactopt.verify.contact: Lyapunov, invariance and safety certificates and control
design through contact without enumerating hybrid modes (thesis chapter 6).

- :mod:`.polyform` — the polynomial form of a ContactSystem (6.2.5);
- :mod:`.conditions` — the admissible set (3.6), (6.2), the separable contact conditions
  (6.11)–(6.17) and their 3D variant (6.18)–(6.21), imposed by the S-procedure;
- :mod:`.builder` — one builder for all programs (fixed or decision V, G_O, G_I, u);
- :mod:`.programs` — global (6.22), regional (6.25), bisection, safety (6.26);
- :mod:`.control` — control design (6.27) by Algorithm 6.1;
- :mod:`.certify` — the independent check, per condition, with margins;
- :mod:`.validation` — sampled simulations against a verified region.
"""
from .certify import CertificateCheck, ConditionCheck, certify
from .conditions import Claim, contact_claim, flow_claim, impose, lyapunov_claims
from .control import design_controller, feedback
from .polyform import FormOptions, PolynomialForm, polynomial_form
from .programs import (VerifyOptions, verify_global, verify_region, verify_region_bisection,
                       verify_safety)
from .result import Verification

__all__ = ["CertificateCheck", "Claim", "ConditionCheck", "FormOptions", "PolynomialForm",
           "Verification", "VerifyOptions", "certify", "contact_claim", "design_controller",
           "feedback", "flow_claim",
           "impose", "lyapunov_claims", "polynomial_form", "verify_global", "verify_region",
           "verify_region_bisection", "verify_safety"]
