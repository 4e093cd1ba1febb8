"""A small model-transformation engine with ATL's semantics.

* matched rules: a source pattern (a class, plus a guard) and target patterns; for every match the engine first
  *creates* all target elements of all rules (match phase), then *applies* each rule (bindings and the imperative
  ``do`` part, in one function), so bindings can resolve any source element to its targets;
* the most specific rule wins when several rules' source classes match an element (an extension task subclass gets
  its own rule if it has one, its parent's otherwise);
* lazy rules (new targets at every call), unique lazy rules (one set of targets per source tuple), called rules
  (parameters, targets, imperative body) and helpers (queries, optionally cached);
* a trace of links from source elements to the targets each rule made, with ATL's ``resolveTemp``, saved as a
  ``trace.ecore`` model whose links refer to the source and target elements by cross-document references;
* deterministic output: sources are visited in containment order, rules in declaration order.

Example::

    t = Transformation("families2persons")

    @t.matched_rule("Member", to={"p": ("persons", "Person")})
    def Member2Person(ctx, s, p):
        p.fullName = s.firstName
"""

from .trace import Link, Trace
from .transformation import Context, Rule, Transformation, TransformationError

__all__ = ["Transformation", "Context", "Rule", "Trace", "Link", "TransformationError"]
