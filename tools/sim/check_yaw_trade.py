#!/usr/bin/env python3
"""The same speed-loss run with the allocator's yaw-for-thrust trade (the default) and with
--no-yaw-trade. Rotor 1 at alpha = beta = 0.64 cannot hold m g at zero yaw torque on the
paper's testbed (4 x 0.64 x rho x Omega_max^2 = 2.61 N < 3.02 N, docs/allocation.md), so
without the trade the vehicle must sink; with it the law that knows the fault holds
altitude by letting yaw go. Usage: check_yaw_trade.py TRADE_DIR NO_TRADE_DIR"""
import json
import sys

trade, no_trade = (json.load(open(d + "/metrics.json")) for d in sys.argv[1:3])
bad = []
if trade.get("yaw_trade") is not True:
    bad.append("default run: yaw_trade %r, expected true" % trade.get("yaw_trade"))
if no_trade.get("yaw_trade") is not False:
    bad.append("--no-yaw-trade run: yaw_trade %r, expected false" % no_trade.get("yaw_trade"))
lost_t, lost_n = trade["altitude_loss_m"], no_trade["altitude_loss_m"]
if not lost_t < 1.0:
    bad.append("with the trade the altitude loss is %.3f m, expected < 1 m" % lost_t)
if not lost_n > 10.0:
    bad.append("without the trade the altitude loss is %.3f m, expected > 10 m (it cannot hover)" % lost_n)
if trade.get("diverged") or no_trade.get("diverged"):
    bad.append("a run diverged")
for b in bad:
    print("check_yaw_trade: " + b)
print("check_yaw_trade: altitude lost %.3f m with the trade, %.3f m without" % (lost_t, lost_n))
sys.exit(1 if bad else 0)
