description: >
  The MHSG control result over the CDA map (the paper's Fig. 18): torque deviation
  reduction, peak-to-peak reduction and MHSG average power of the paper's controller and
  of the limit-aware one, at 5 speeds x 4 BMEPs in two-cylinder mode.
model: ../cda.yaml
grid:
  speed: "[1000, 1500, 2000, 2500, 3000] rpm"
  bmep: "[2, 3, 4, 5] bar"
# normal mode (four cylinders) at every point: the fuel benefit of CDA with the MHSG
# (its net electric energy charged at the study's generation efficiency)
reference: ../normal.yaml
