"""The basal ganglia of Gurney, Prescott & Redgrave (2001) and its published variants.

Every nucleus has one leaky-integrator unit per action channel, ``tau da/dt = u - a`` with
``tau = 40 ms`` (decay rate k = 25 s^-1), and the piecewise-linear output
``y = clip(a - epsilon, 0, 1)`` (slope m = 1). With salience ``c`` and dopamine level
``lambda`` the inputs are (Gurney, Prescott & Redgrave 2001, *A computational model of action
selection in the basal ganglia*, Biol. Cybern. 84, parts I and II; the numbers are those of
``shared/reference/gpr-model.md``, which agree across the original MATLAB code on ModelDB,
Nengo's ``networks/actionselection.py``, Girard's CBG and a ReScience replication)::

    u_D1  = c (1 + lambda)
    u_D2  = c (1 - lambda)
    u_STN = c - 1.0 y_GPe
    u_GPe = 0.9 sum_j y_STN,j - 1.0 y_D2
    u_GPi = 0.9 sum_j y_STN,j - 0.3 y_GPe - 1.0 y_D1

The circuit is built only from the public :class:`~neurorat.circuits.Circuit` API, so every
weight is a named projection (``"stn->gpi"``), every nucleus can be lesioned by name, and the
dopamine level is the circuit parameter ``dopamine`` (a lesion ``"dopamine=0.05"`` or
``compile_circuit(bg, dt).params(dopamine=0.05)`` changes it without recompiling).
"""

from __future__ import annotations

from collections.abc import Mapping

from neurorat._names import unknown_name_message
from neurorat.circuits.builder import Circuit
from neurorat.circuits.description import CircuitDescription
from neurorat.populations import LeakyIntegrator, Ramp

VARIANTS = ("gpr2001", "humphries2002", "gurney2004", "prescott2006")
"""Model variants :func:`basal_ganglia` can build."""

AREA = "basal_ganglia"
LOOP_AREA = "thalamocortical"

NUCLEI = ("striatum_d1", "striatum_d2", "stn", "gpe", "gpi")
"""The basal ganglia nuclei of every variant, in build order."""

LOOP = ("cortex", "thalamus", "trn")
"""The thalamo-cortical loop populations added by ``prescott2006``."""

THRESHOLDS = {
    # Gurney, Prescott & Redgrave (2001) part II, table of output thresholds epsilon.
    "striatum_d1": 0.2,
    "striatum_d2": 0.2,
    "stn": -0.25,
    "gpe": -0.2,
    "gpi": -0.2,
    # Thalamo-cortical loop (Prescott et al. 2006; Humphries & Gurney 2002). Public
    # implementations differ here; we take epsilon = 0 for all three, as in Girard's Python
    # implementation of the Prescott et al. (2006) "GPR" loop (thalamusFC.py, I_Th = I_FC =
    # I_TRN = 0): a loop unit is silent without net excitation.
    "cortex": 0.0,
    "thalamus": 0.0,
    "trn": 0.0,
}
"""Output thresholds epsilon of each population (sources in the comments)."""

TAU = 0.04
"""Time constant of every unit in seconds: k = 25 s^-1 (Gurney et al. 2001, part II)."""

DOPAMINE = 0.2
"""Default dopamine level lambda (Gurney et al. 2001, part II)."""

_GPR2001 = {
    # (source, target, weight, pattern); Gurney, Prescott & Redgrave (2001) part II.
    "salience->striatum_d1": ("salience", "striatum_d1", 1.0, "one_to_one"),
    "salience->striatum_d2": ("salience", "striatum_d2", 1.0, "one_to_one"),
    "salience->stn": ("salience", "stn", 1.0, "one_to_one"),
    "striatum_d1->gpi": ("striatum_d1", "gpi", -1.0, "one_to_one"),
    "striatum_d2->gpe": ("striatum_d2", "gpe", -1.0, "one_to_one"),
    "stn->gpe": ("stn", "gpe", 0.9, "all_to_all"),
    "stn->gpi": ("stn", "gpi", 0.9, "all_to_all"),
    "gpe->stn": ("gpe", "stn", -1.0, "one_to_one"),
    "gpe->gpi": ("gpe", "gpi", -0.3, "one_to_one"),
}

_DOPAMINE_MODULATION = {"striatum_d1": {"dopamine": 1.0}, "striatum_d2": {"dopamine": -1.0}}


def variant_projections(variant: str) -> dict[str, tuple[str, str, float, str]]:
    """The projections of ``variant`` as ``name -> (source, target, weight, pattern)``.

    - ``gpr2001``: Gurney, Prescott & Redgrave (2001), part II.
    - ``humphries2002``: STN weights 0.8 (STN->GPe, STN->GPi) and GPe->GPi -0.4 (Humphries &
      Gurney 2002, *Network* 13, as summarised in ``shared/reference/gpr-model.md``).
    - ``gurney2004``: adds GPi->GPi and GPe->GPe lateral inhibition -0.2 onto the *other*
      channels (``all_but_self``) and D1->GPe -0.25 (Gurney, Humphries, Wood, Prescott &
      Redgrave 2004, *Neural Networks* 17).
    - ``prescott2006``: the thalamo-cortical loop of Prescott et al. (2006, *Neural Networks*
      19): striatal and STN input ``0.5 c + 0.5 y_cortex``; cortex receives ``c + y_thalamus``;
      GPi->thalamus -1, GPi->TRN -0.2, cortex<->thalamus +1, cortex->TRN +1, thalamus->TRN +1,
      TRN->thalamus -0.4 between channels (``"trn->thalamus"``) and -0.125 within a channel
      (``"trn->thalamus.within"``).
    """
    check_variant(variant)
    p = dict(_GPR2001)
    if variant == "humphries2002":
        p["stn->gpe"] = ("stn", "gpe", 0.8, "all_to_all")
        p["stn->gpi"] = ("stn", "gpi", 0.8, "all_to_all")
        p["gpe->gpi"] = ("gpe", "gpi", -0.4, "one_to_one")
    elif variant == "gurney2004":
        p["gpi->gpi"] = ("gpi", "gpi", -0.2, "all_but_self")
        p["gpe->gpe"] = ("gpe", "gpe", -0.2, "all_but_self")
        p["striatum_d1->gpe"] = ("striatum_d1", "gpe", -0.25, "one_to_one")
    elif variant == "prescott2006":
        for target in ("striatum_d1", "striatum_d2", "stn"):
            p[f"salience->{target}"] = ("salience", target, 0.5, "one_to_one")
            p[f"cortex->{target}"] = ("cortex", target, 0.5, "one_to_one")
        p.update(
            {
                "salience->cortex": ("salience", "cortex", 1.0, "one_to_one"),
                "thalamus->cortex": ("thalamus", "cortex", 1.0, "one_to_one"),
                "cortex->thalamus": ("cortex", "thalamus", 1.0, "one_to_one"),
                "gpi->thalamus": ("gpi", "thalamus", -1.0, "one_to_one"),
                "trn->thalamus": ("trn", "thalamus", -0.4, "all_but_self"),
                "trn->thalamus.within": ("trn", "thalamus", -0.125, "one_to_one"),
                "cortex->trn": ("cortex", "trn", 1.0, "one_to_one"),
                "thalamus->trn": ("thalamus", "trn", 1.0, "one_to_one"),
                "gpi->trn": ("gpi", "trn", -0.2, "one_to_one"),
            }
        )
    return p


def check_variant(variant: str) -> str:
    """Return ``variant`` if it is one of :data:`VARIANTS`, else raise ``ValueError`` naming
    the nearest valid variant."""
    if variant not in VARIANTS:
        raise ValueError(unknown_name_message("variant", variant, VARIANTS))
    return variant


def basal_ganglia(
    n_channels: int = 6,
    dopamine: float = DOPAMINE,
    variant: str = "gpr2001",
    *,
    weights: Mapping[str, float] | None = None,
    thresholds: Mapping[str, float] | None = None,
    tau: float = TAU,
    slope: float = 1.0,
    method: str = "zoh",
    name: str | None = None,
    neurons: str = "rate",
    neurons_per_channel: int | None = None,
    seed: int | None = None,
) -> CircuitDescription:
    """Build the basal ganglia (and for ``prescott2006`` its thalamo-cortical loop).

    Parameters
    ----------
    n_channels : number of action channels N (one unit per channel in every nucleus;
        6 in Gurney et al. 2001, part II).
    dopamine : default of the ``dopamine`` circuit parameter lambda in [0, 1] (0.2: Gurney et
        al. 2001). It scales salience->striatum_d1 by ``(1 + lambda)`` and salience->striatum_d2
        by ``(1 - lambda)`` (also cortex->striatum in ``prescott2006``).
    variant : one of :data:`VARIANTS` (see :func:`variant_projections` for the sources).
    weights : overrides of projection weights by projection name, e.g. ``{"stn->gpi": 0.8}``.
    thresholds : overrides of output thresholds epsilon by population name.
    tau : time constant of every unit (s); 0.04 s, i.e. k = 25 s^-1 (Gurney et al. 2001).
    slope : output slope m (1 in Gurney et al. 2001).
    method : ``"zoh"`` (exact update with the input held over a step) or ``"euler"``.
    neurons : ``"rate"`` (one leaky-integrator unit per nucleus and channel, the model as
        published) or ``"lif"``: every unit becomes a pool of ``neurons_per_channel`` leaky
        integrate-and-fire neurons (default 100) whose decoded rate stands in for the unit's
        output, with per-neuron tuning drawn from ``seed`` (default 0); see
        :func:`~neurorat.circuits.spiking_basal_ganglia.spiking_circuit` and
        ``docs/spiking.md``. Run it at a fine time step
        (:data:`~neurorat.circuits.spiking_basal_ganglia.SPIKING_DT`, 0.1 ms).

    Returns
    -------
    A :class:`~neurorat.circuits.CircuitDescription` (immutable; extend it with
    ``Circuit.from_description``) with input ``salience`` (dim ``channel``, coords
    1..N), populations ``striatum_d1``, ``striatum_d2``, ``stn``, ``gpe``, ``gpi`` (area
    ``basal_ganglia``) plus ``cortex``, ``thalamus``, ``trn`` (area ``thalamocortical``) for
    ``prescott2006``, and the parameter ``dopamine``.
    """
    check_variant(variant)
    from neurorat._seeds import check_seed
    from neurorat.circuits import spiking_basal_ganglia as spiking

    if neurons not in spiking.NEURONS:
        raise ValueError(unknown_name_message("neurons", str(neurons), spiking.NEURONS))
    if neurons == "rate" and (neurons_per_channel is not None or seed is not None):
        raise ValueError(
            "neurons_per_channel= and seed= are for neurons='lif' (a rate unit has no neurons "
            "to draw)"
        )
    if neurons == "lif":
        per_channel = spiking.NEURONS_PER_CHANNEL if neurons_per_channel is None else (
            spiking.check_neurons_per_channel(neurons_per_channel))  # fmt: skip
        seed = check_seed(0 if seed is None else seed)
    if isinstance(n_channels, bool) or not isinstance(n_channels, int) or n_channels < 1:
        raise ValueError(f"n_channels must be a positive integer, got {n_channels!r}")
    if not 0.0 <= float(dopamine) <= 1.0:
        raise ValueError(f"dopamine must lie in [0, 1], got {dopamine!r}")
    projections = variant_projections(variant)
    populations = NUCLEI + (LOOP if variant == "prescott2006" else ())
    eps = {k: THRESHOLDS[k] for k in populations}
    for key, value in (thresholds or {}).items():
        if key not in eps:
            raise ValueError(unknown_name_message("population", key, eps))
        eps[key] = float(value)
    w = {k: v[2] for k, v in projections.items()}
    for key, value in (weights or {}).items():
        if key not in w:
            raise ValueError(unknown_name_message("projection", key, w))
        w[key] = value

    coords = list(range(1, n_channels + 1))
    circuit = Circuit(name or f"basal_ganglia[{variant}]")
    circuit.add_input("salience", n_channels, dim="channel", coords=coords)
    circuit.add_parameter(
        "dopamine",
        float(dopamine),
        low=0.0,
        high=1.0,
        doc="dopamine level lambda: D1 gain (1 + lambda), D2 gain (1 - lambda)",
    )
    for pop in populations:
        unit = LeakyIntegrator(
            n_channels, tau=tau, output=Ramp(threshold=eps[pop], slope=slope), method=method
        )
        area = AREA if pop in NUCLEI else LOOP_AREA
        circuit.add_population(pop, unit, area=area, dim="channel", coords=coords)
    for key, (source, target, _, pattern) in projections.items():
        modulation = _DOPAMINE_MODULATION.get(target) if source in ("salience", "cortex") else None
        name_arg = None if key == f"{source}->{target}" else key
        circuit.connect(source, target, w[key], pattern, name=name_arg, modulation=modulation)
    if neurons == "lif":
        return spiking.spiking_circuit(circuit, per_channel, seed)
    return circuit.build()
