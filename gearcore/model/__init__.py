"""The model: Bartelmus's four-inertia torsional gearbox and its solver (docs/model.md).

- `params`: every input, declared once, and the presets; `figures`: the paper's
  figures as data (parameter sets and panels; imports nothing);
- `geometry`, `mesh`, `motor`, `friction`, `scenarios`: the equations, each in one
  function (the mesh, motor, friction and load functions compiled with numba);
- `kernel`: the compiled right-hand side and integrator;
- `simulate`: parameters -> packed arrays -> kernel -> `result.Result`;
- `modal`: the linear modes (f_n, T_n, the resonance ratio N).

Nothing here imports the other rooms of gearcore (diagnostics, plotting, studies).
"""
