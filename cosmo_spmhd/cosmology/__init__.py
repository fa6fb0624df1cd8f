"""Everything an expanding box adds: the background (``background``: a(t), H(a), growth,
FLAMINGO parameters), the internal units of comoving runs (``units``), the comoving
conventions of each field (``comoving``: a-exponents, comoving time-step limits) and the
comoving kick-drift-kick (``step``)."""
