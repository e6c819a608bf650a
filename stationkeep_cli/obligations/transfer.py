"""The abstraction transfer: what a claim about the polynomial model says about the original
system (issue 15 section 2).

A variable ``v`` with ``abstracts: A`` stands for the term ``A`` of the original variables
(``g`` for ``cos(phi)``, ``e`` for ``1/d``).  An original state ``x`` is the model state
``(x, A(x))``; the abstraction claim shows that the model's flow is the image of the original
flow (obligations/coherence.py).  A model claim ``coherence & init -> [alpha] post`` therefore
carries over to the original states whose image satisfies ``coherence & init``.  Two things can
make that empty or misleading, and both are checked here:

* **derived relations**: the polynomial relations every image ``(x, A(x))`` satisfies, found by
  rule from the shape of the abstracted terms and each equation checked by exact substitution
  (sympy simplifies it to 0): a ``cos``/``sin`` pair over one argument gives ``g^2 + h^2 = 1``
  (``cos`` or ``sin`` alone ``-1 <= g <= 1``), ``e`` abstracting ``1/p`` gives ``e*p = 1`` and
  ``p != 0``, ``r`` abstracting ``sqrt(p)`` gives ``r^2 = p & r >= 0``.  Other terms give
  no relation (their conjuncts can only be restrictions);
* **each conjunct of coherence** either *follows* from the relations (obligation
  ``abstraction/coherence/<n>``: relations -> conjunct, decided) or is a *restriction* of the
  original states (a hypothesis of every theorem, like ``d > 0``); one that *contradicts* them
  (``abstraction/coherence/<n>/contradicts``: relations -> !conjunct, proved) leaves no
  original state at all: the abstraction claim is not proved;
* **non-vacuity**: a claim's initial set ``coherence & init & relations`` has a state
  (``<claim>/nonvacuous``: its negation refuted by an exact state), and that state is the image
  of an original state: angles the formula does not constrain are set from their cos/sin pair
  (``atan2``), ``p`` from ``1/p``, and every link ``v = A(x)`` is checked exactly.  A claim whose
  initial set is proved empty is vacuous (not proved).
"""
from __future__ import annotations

from dataclasses import dataclass

import sympy

from ..backends.base import exact_sign, falsifies, format_value
from ..obligation import Obligation, Provenance
from ..spec.formula import to_infix
from ..spec.model import HybridModel
from .coherence import coherence_atoms

__all__ = ["Relation", "derived_relations", "relations_formula", "coherence_obligations",
           "contradiction_obligation", "nonvacuity_obligation", "original_state",
           "Classification", "classify", "transfer_text", "conjunct_text"]


@dataclass(frozen=True)
class Relation:
    formula: sympy.Basic           # over the model's variables
    source: str                    # the rule that gave it, e.g. "g = cos(phi), h = sin(phi)"


def _angle_pairs(abst: dict) -> dict:
    """argument -> {"cos": v, "sin": w} for the abstracted cos/sin terms."""
    pairs: dict = {}
    for v, term in abst.items():
        if isinstance(term, (sympy.cos, sympy.sin)):
            pairs.setdefault(term.args[0], {})[type(term).__name__] = v
    return pairs


def _checked_equation(lhs: sympy.Expr, abst: dict) -> bool:
    """Does ``lhs = 0`` hold identically once every variable is its abstracted term?  First
    with sin(a)^2 written 1 - cos(a)^2 and expanded (an identity: 0 there is 0 here; the
    cos/sin pair's relation in a millisecond), else by sympy's simplification (40 ms)."""
    back = sympy.expand(lhs.subs(abst, simultaneous=True))
    plain = back
    for s in back.atoms(sympy.sin):
        plain = plain.subs(s ** 2, 1 - sympy.cos(s.args[0]) ** 2)
    if sympy.expand(plain) == 0:
        return True
    return sympy.simplify(sympy.trigsimp(back)) == 0


_DERIVED: dict = {}   # id(model) -> (weak reference to the model, its relations)


def derived_relations(model: HybridModel) -> list[Relation]:
    """The polynomial relations every image of an original state satisfies (see the module
    docstring); each equation is checked by exact substitution (ValueError when one fails: a
    bug in the rule).  Found once per model (immutable; the check of each equation simplifies
    trigonometric terms, and a check asks for them three times)."""
    import weakref
    hit = _DERIVED.get(id(model))
    if hit is not None and hit[0]() is model:
        return list(hit[1])
    out = _derive_relations(model)
    _DERIVED[id(model)] = (weakref.ref(model), tuple(out))
    return out


def _derive_relations(model: HybridModel) -> list[Relation]:
    abst = model.abstractions()
    back_to_vars = {term: v for v, term in abst.items()}
    out: list[Relation] = []

    def equation(lhs, rhs, source):
        if not _checked_equation(lhs - rhs, abst):
            raise ValueError(f"derived relation {lhs} = {rhs} fails")  # pragma: no cover
        out.append(Relation(sympy.Eq(lhs, rhs), source))

    for arg, pair in _angle_pairs(abst).items():
        if "cos" in pair and "sin" in pair:
            g, h = pair["cos"], pair["sin"]
            equation(g**2 + h**2, 1, f"{g} = cos({to_infix(arg)}), {h} = sin({to_infix(arg)})")
        else:
            (kind, v), = pair.items()
            out.append(Relation(sympy.Le(v**2 - 1, 0), f"{v} = {kind}({to_infix(arg)})"))
    for v, term in abst.items():
        base, power = term.as_base_exp()
        source = f"{v} = {to_infix(term)}"
        p = base.xreplace(back_to_vars)    # the argument, in the model's variables
        if power == -1:
            equation(v * p, 1, source)
            out.append(Relation(sympy.Ne(sympy.expand(p), 0), source))
        elif power == sympy.Rational(1, 2):
            equation(v**2, p, source)
            out.append(Relation(sympy.Ge(v, 0), source))
    return out


def relations_formula(relations) -> sympy.Basic:
    return sympy.And(*[r.formula for r in relations])


def _line(model: HybridModel):
    return model.spec.line("coherence")


def coherence_obligations(model: HybridModel, relations) -> list[Obligation]:
    """``abstraction/coherence/<n>``: the relations imply the n-th conjunct of coherence."""
    R = relations_formula(relations)
    rel_text = " & ".join(to_infix(r.formula) for r in relations) or "true"
    return [Obligation(
        id=f"abstraction/coherence/{n}",
        formula=sympy.Implies(R, atom, evaluate=False) if relations else atom,
        description=(f"coherence conjunct {conjunct_text(model, atom)} follows from the "
                     f"relations of the "
                     f"abstraction links ({rel_text})"),
        provenance=Provenance("abstraction", lemma="coherence", premise=str(n),
                              line=_line(model)),
        kind="implication", context=model.constant_facts)
        for n, atom in enumerate(coherence_atoms(model), 1)]


def contradiction_obligation(model: HybridModel, relations, n: int) -> Obligation:
    """``abstraction/coherence/<n>/contradicts``: the relations exclude the n-th conjunct (no
    original state satisfies it).  Proved means contradiction; refuted means consistent."""
    atom = coherence_atoms(model)[n - 1]
    R = relations_formula(relations)
    return Obligation(
        id=f"abstraction/coherence/{n}/contradicts",
        formula=sympy.Not(sympy.And(R, atom)),
        description=(f"coherence conjunct {conjunct_text(model, atom)} contradicts the "
                     f"relations of the "
                     f"abstraction links: no original state satisfies it"),
        provenance=Provenance("abstraction", lemma="coherence", premise=f"{n}/contradicts",
                              line=_line(model)),
        kind="refutation", context=model.constant_facts)


def nonvacuity_obligation(model: HybridModel, relations, claim_id: str, init,
                          line: int | None = None) -> Obligation:
    """``<claim>/nonvacuous``: no state satisfies ``coherence & init & relations``.  Proved
    means the claim is vacuous; a counterexample is a candidate initial state
    (``original_state`` turns it into an original one, exactly checked)."""
    start = sympy.And(model.coherence, init, relations_formula(relations))
    return Obligation(
        id=f"{claim_id}/nonvacuous",
        formula=sympy.Not(start),
        description=(f"no initial state: coherence & {to_infix(init)} & the relations of the "
                     f"abstraction links have no common state (refuted by a state: the claim "
                     f"is not vacuous)"),
        provenance=Provenance(claim_id.split("/")[0], lemma=claim_id.split("/", 1)[-1],
                              premise="nonvacuous", line=line),
        kind="refutation", context=model.constant_facts)


# ------------------------------------------------------------------------ witness states

def _set_free_angles(model: HybridModel, values: dict, free: set) -> None:
    """Angles the formula leaves free take the value of their cos/sin pair (atan2), mapped
    into the variable's range when it has one."""
    abst = model.abstractions()
    for arg, pair in _angle_pairs(abst).items():
        if not isinstance(arg, sympy.Symbol) or arg.name in values or arg in free:
            continue
        c = values.get(pair["cos"].name) if "cos" in pair else None
        s = values.get(pair["sin"].name) if "sin" in pair else None
        if c is not None and s is not None:
            angle = sympy.atan2(s, c)
        elif c is not None:
            angle = sympy.acos(c)
        elif s is not None:
            angle = sympy.asin(s)
        else:
            continue
        # atan2 and asin lie in (-pi, pi]: a range [0, 2*pi) takes the negative ones + 2*pi
        if _starts_at_zero(model, arg) and s is not None and exact_sign(s) < 0:
            angle = angle + 2 * sympy.pi
        values[arg.name] = angle


def _starts_at_zero(model: HybridModel, sym) -> bool:
    return any(v.symbol == sym and v.range is not None and v.range[0] == 0
               for v in model.variables)


def _set_free_denominators(model: HybridModel, values: dict, free: set) -> None:
    """A variable ``x`` abstracted as ``e = 1/x`` and left free by the formula is ``1/e``."""
    for v, term in model.abstractions().items():
        base, power = term.as_base_exp()
        if power == -1 and isinstance(base, sympy.Symbol) and base not in free \
                and base.name not in values and values.get(v.name, 0) != 0:
            values[base.name] = 1 / values[v.name]


def _link_holds(model: HybridModel, values: dict, v, term) -> bool:
    subs = {s: values[s.name] for s in term.free_symbols if s.name in values}
    if len(subs) < len(term.free_symbols) or v.name not in values:
        return False
    diff = sympy.simplify(term.xreplace(subs) - values[v.name])
    if diff == 0:
        return True
    try:
        return exact_sign(diff) == 0
    except Exception:  # noqa: BLE001 - undecided: not shown
        return False


def original_state(model: HybridModel, ob: Obligation, counterexample: dict) -> dict | None:
    """The decider's state of ``coherence & init & relations`` (the counterexample to
    ``ob``), completed into the image of an original state and checked exactly: it satisfies
    the formula and every link ``v = A(x)``.  None when that is not shown."""
    values = dict(counterexample)
    free = ob.closed_formula.free_symbols
    _set_free_angles(model, values, free)
    _set_free_denominators(model, values, free)
    for v, term in model.abstractions().items():
        if not _link_holds(model, values, v, term):
            return None
    for c in model.constants.values():
        if c.value is not None:
            values.setdefault(c.name, c.value)
    if falsifies(ob, values) is not True:
        return None
    return {v.name: values[v.name] for v in model.variables if v.name in values}


# ------------------------------------------------------------------------ the verdict

@dataclass(frozen=True)
class Classification:
    """The coherence conjuncts sorted by what the links say of them."""

    follows: tuple = ()            # (n, atom): implied by the relations
    restricts: tuple = ()          # (n, atom): consistent with them, not implied (hypotheses)
    contradicts: tuple = ()        # (n, atom): excluded by them
    undecided: tuple = ()          # (n, atom, reason)

    @property
    def sound(self) -> bool:
        return not self.contradicts and not self.undecided


def classify(atoms, follows_results, contradiction_results: dict) -> Classification:
    """From the decided ``abstraction/coherence/<n>`` results (one per atom) and, for those
    not proved, the ``.../contradicts`` results (n -> Result)."""
    from ..backends.base import Verdict
    follows, restricts, contradicts, undecided = [], [], [], []
    for n, (atom, r) in enumerate(zip(atoms, follows_results), 1):
        if r.verdict is Verdict.PROVED:
            follows.append((n, atom))
            continue
        c = contradiction_results.get(n)
        if c is not None and c.verdict is Verdict.PROVED:
            contradicts.append((n, atom))
        elif c is not None and c.verdict is Verdict.REFUTED:
            restricts.append((n, atom))
        else:
            undecided.append((n, atom, (c.reason if c is not None else r.reason) or "undecided"))
    return Classification(tuple(follows), tuple(restricts), tuple(contradicts), tuple(undecided))


def conjunct_text(model: HybridModel, atom) -> str:
    """A coherence conjunct as the spec wrote it (``atom`` is its normal form ``p ~ 0``)."""
    from ..maths.lie import atoms_nnf
    c = model.coherence
    for written in (c.args if isinstance(c, sympy.And) else (c,)):
        if atoms_nnf(written) == atom:
            return to_infix(written)
    return to_infix(atom)


def _links(model: HybridModel) -> str:
    return ", ".join(f"{v.name} = {to_infix(v.abstracts)}" for v in model.variables
                     if v.abstracts is not None)


def transfer_text(model: HybridModel, klass: Classification, witness: dict,
                  verbose: bool = False) -> str:
    """What was proved about the original system (the scope note of a transferred claim);
    the original initial state that shows it is not vacuous only with ``verbose`` (which state
    a decider finds first may vary)."""
    hyps = " & ".join(conjunct_text(model, a) for _, a in klass.restricts)
    follows = ", ".join(conjunct_text(model, a) for _, a in klass.follows)
    state = ", ".join(f"{v.name}={format_value(witness[v.name])}" for v in model.variables
                      if v.abstracts is None and v.name in witness)
    text = f"holds for the original system ({_links(model)})"
    text += f" from its initial states with {hyps} (hypothesis)" if hyps else ""
    if follows:
        text += f"; {follows} follow{'s' if len(klass.follows) == 1 else ''} from the links"
    return text + "; not vacuous" + (f" (e.g. {state})" if verbose else
                                     " (an original initial state is checked exactly)")
