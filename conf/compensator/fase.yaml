# Feature-attention symbiotic estimation (Table 1 row E): feature + attention branches, no TM.
# VE's arguments (ve.yaml), with the attention branch: the three keys ve.yaml marks FASE/SyncNet act here.
defaults:
  - ve
  - _self_
name: fase
