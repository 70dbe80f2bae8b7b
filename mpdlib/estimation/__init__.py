"""Estimators and the fusion of late measurements.

* :mod:`~mpdlib.estimation.ekf` -- the augmented EKF on filterpy (chapter 5, appendix A);
* :mod:`~mpdlib.estimation.ukf` -- the augmented UKF on filterpy (appendix A);
* :mod:`~mpdlib.estimation.switched` -- one EKF per band of main-pump flow (section 7.3);
* :mod:`~mpdlib.estimation.fusion` -- exact rollback fusion of late BHP (section 6.4);
* :mod:`~mpdlib.estimation.batched` -- the EKF and the rollback vectorised over runs;
* :mod:`~mpdlib.estimation.validation` -- checks of raw samples, flows and packet stamps, the flat-line test;
* :mod:`~mpdlib.estimation.gating` -- the NIS gate, its run-of-rejections policy, the NIS monitor;
* :mod:`~mpdlib.estimation.guard` -- the live-data guard between sensors and a single filter.
"""
