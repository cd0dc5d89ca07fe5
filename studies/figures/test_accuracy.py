"""Tests of accuracy.py's numerics (run by CTest with the system python3; no third-party packages)."""
import math
import os
import sys
import unittest

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import accuracy  # noqa: E402


class EllipticIntegrals(unittest.TestCase):
    def test_known_values(self):
        # Abramowitz & Stegun, table 17.1: K(1/2), E(1/2); K(0) = E(0) = pi/2.
        K, E = accuracy.agm_K_E(0.5)
        self.assertAlmostEqual(K, 1.8540746773013719, delta=4e-16)
        self.assertAlmostEqual(E, 1.3506438810476755, delta=4e-16)
        K, E = accuracy.agm_K_E(0.0)
        self.assertEqual((K, E), (math.pi / 2, math.pi / 2))

    def test_case_study_elasticas(self):
        # The case study's strands (case-study.md, "Known values"), B2 = 21.6 N m^2.
        for l_init, l_tar, ref in [(6.0, 3.9, 13.6928972), (5.5, 4.0, 11.3756582), (7.5, 5.1, 9.92524031)]:
            self.assertAlmostEqual(accuracy.continuum_elastica_energy(21.6, l_init, l_tar), ref, delta=1e-7)


class Richardson(unittest.TestCase):
    def test_recovers_order_and_limit(self):
        ns = [10, 20, 40, 80]
        Es = [2.0 + 3.0 / n ** 2 for n in ns]
        out = accuracy.richardson(ns, Es)
        self.assertEqual([n for (n, _, _) in out], [40, 80])
        for (_, p, e) in out:
            self.assertAlmostEqual(p, 2.0, places=9)
            self.assertAlmostEqual(e, 2.0, places=12)

    def test_refuses_oscillating_sequences(self):
        out = accuracy.richardson([10, 20, 40], [1.0, 0.5, 0.7])
        self.assertEqual(out, [(40, None, None)])

    def test_skips_non_doubling_counts(self):
        self.assertEqual(accuracy.richardson([10, 20, 30], [1.0, 0.5, 0.4]), [])


if __name__ == "__main__":
    unittest.main()
