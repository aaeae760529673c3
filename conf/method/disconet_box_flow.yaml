# @package _global_
# DiscoNet + box flow (box_flow: the senders' detected cars moved along their tracks in the received maps).
defaults:
  - override /fuser: disconet
  - override /compensator: box_flow
