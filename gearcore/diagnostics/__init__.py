"""Diagnostics: what an analyst does with a vibration signal, simulated or measured.

- `signals`: a measured-like housing signal and a tachometer from a run;
- `tsa`: synchronous averaging in the angle domain and its derived signals;
- `spectra`, `envelope`, `cepstrum`, `runup`: spectra, envelope and kurtogram,
  cepstrum, and the run-up maps (plain functions of arrays);
- `indicators`: condition indicators of an average; `correlation`: Pearson's r;
- `measurement`: a recorder's file read, triggered and averaged;
- `fit`: which fault on which tooth explains a measured average;
- `analysis`: the Diagnostics tab's and ``gearcore diagnose``'s views as data.

Imports the model, never the studies or the plots.
"""
