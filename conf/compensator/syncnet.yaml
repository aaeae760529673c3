# SyncNet = FASE + time modulation (Table 1 row F; scales=1 gives row D).
defaults:
  - fase
  - _self_
name: syncnet
time_modulation: true   # blend with the newest received map by a learnt, latency-aware confidence
