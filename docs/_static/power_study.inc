.. list-table:: street: test metrics, mean ± std over 5 seeds
   :header-rows: 1

   * - variant
     - Abs Rel
     - δ<1.25
     - median normal error°
   * - Ours (no d-n) = Eq. 7 baseline
     - 0.191 ± 0.015
     - 0.718 ± 0.039
     - 42.014 ± 4.623
   * - Ours (full)
     - 0.188 ± 0.014
     - 0.724 ± 0.033
     - 37.237 ± 3.105
   * - Ours (full, d-n alpha = 1)
     - 0.192 ± 0.016
     - 0.723 ± 0.036
     - 37.397 ± 2.837
   * - constant (train-set mean)
     - 0.580 ± 0.000
     - 0.280 ± 0.000
     - 89.376 ± 0.000

.. list-table:: street: paired differences to the Eq. 7 baseline
   :header-rows: 1

   * - variant
     - metric
     - baseline mean
     - variant - baseline
     - 95 % interval
     - per seed
   * - Ours (full)
     - Abs Rel
     - 0.191
     - -0.0031
     - [-0.0076, +0.0013]
     - -0.007 / +0.004 / -0.010 / -0.004 / +0.001
   * - Ours (full)
     - δ<1.25
     - 0.718
     - +0.0061
     - [-0.0044, +0.0167]
     - +0.012 / -0.005 / +0.020 / -0.012 / +0.016
   * - Ours (full)
     - median normal error°
     - 42.014
     - -4.7775
     - [-6.2067, -3.4416] \*
     - -7.169 / -3.074 / -3.471 / -6.056 / -4.117
   * - Ours (full, d-n alpha = 1)
     - Abs Rel
     - 0.191
     - +0.0006
     - [-0.0071, +0.0111]
     - -0.010 / -0.003 / -0.007 / +0.021 / +0.001
   * - Ours (full, d-n alpha = 1)
     - δ<1.25
     - 0.718
     - +0.0051
     - [-0.0142, +0.0159]
     - +0.013 / +0.013 / +0.016 / -0.033 / +0.018
   * - Ours (full, d-n alpha = 1)
     - median normal error°
     - 42.014
     - -4.6179
     - [-6.6462, -3.3972] \*
     - -8.653 / -3.909 / -3.284 / -3.255 / -3.989

(\*: the interval excludes 0)

.. list-table:: room-stride5: test metrics, mean ± std over 3 seeds
   :header-rows: 1

   * - variant
     - Abs Rel
     - δ<1.25
     - median normal error°
   * - Ours (no d-n) = Eq. 7 baseline
     - 0.243 ± 0.020
     - 0.595 ± 0.031
     - 76.837 ± 1.363
   * - Ours (full)
     - 0.241 ± 0.017
     - 0.601 ± 0.022
     - 76.523 ± 0.820
   * - Ours (full, d-n alpha = 1)
     - 0.246 ± 0.025
     - 0.588 ± 0.044
     - 77.004 ± 1.652
   * - constant (train-set mean)
     - 0.231 ± 0.000
     - 0.613 ± 0.000
     - 76.050 ± 0.000

.. list-table:: room-stride5: paired differences to the Eq. 7 baseline
   :header-rows: 1

   * - variant
     - metric
     - baseline mean
     - variant - baseline
     - 95 % interval
     - per seed
   * - Ours (full)
     - Abs Rel
     - 0.243
     - -0.0014
     - [-0.0043, +0.0000]
     - -0.004 / +0.000 / -0.000
   * - Ours (full)
     - δ<1.25
     - 0.595
     - +0.0051
     - [+0.0000, +0.0153]
     - +0.015 / +0.000 / +0.000
   * - Ours (full)
     - median normal error°
     - 76.837
     - -0.3134
     - [-0.9403, +0.0000]
     - -0.940 / +0.000 / +0.000
   * - Ours (full, d-n alpha = 1)
     - Abs Rel
     - 0.243
     - +0.0030
     - [-0.0000, +0.0089]
     - +0.009 / +0.000 / -0.000
   * - Ours (full, d-n alpha = 1)
     - δ<1.25
     - 0.595
     - -0.0077
     - [-0.0231, +0.0000]
     - -0.023 / +0.000 / +0.000
   * - Ours (full, d-n alpha = 1)
     - median normal error°
     - 76.837
     - +0.1667
     - [+0.0000, +0.5000]
     - +0.500 / +0.000 / +0.000

(\*: the interval excludes 0)

.. list-table:: room-stride10: test metrics, mean ± std over 3 seeds
   :header-rows: 1

   * - variant
     - Abs Rel
     - δ<1.25
     - median normal error°
   * - Ours (no d-n) = Eq. 7 baseline
     - 0.244 ± 0.022
     - 0.589 ± 0.042
     - 75.867 ± 0.316
   * - Ours (full)
     - 0.239 ± 0.013
     - 0.593 ± 0.034
     - 74.693 ± 2.350
   * - Ours (full, d-n alpha = 1)
     - 0.244 ± 0.022
     - 0.586 ± 0.047
     - 75.829 ± 0.382
   * - constant (train-set mean)
     - 0.231 ± 0.000
     - 0.613 ± 0.000
     - 76.050 ± 0.000

.. list-table:: room-stride10: paired differences to the Eq. 7 baseline
   :header-rows: 1

   * - variant
     - metric
     - baseline mean
     - variant - baseline
     - 95 % interval
     - per seed
   * - Ours (full)
     - Abs Rel
     - 0.244
     - -0.0048
     - [-0.0143, +0.0000]
     - -0.014 / +0.000 / -0.000
   * - Ours (full)
     - δ<1.25
     - 0.589
     - +0.0045
     - [+0.0000, +0.0136]
     - +0.014 / +0.000 / +0.000
   * - Ours (full)
     - median normal error°
     - 75.867
     - -1.1742
     - [-3.5225, +0.0000]
     - -3.522 / +0.000 / +0.000
   * - Ours (full, d-n alpha = 1)
     - Abs Rel
     - 0.244
     - -0.0001
     - [-0.0002, +0.0000]
     - -0.000 / +0.000 / -0.000
   * - Ours (full, d-n alpha = 1)
     - δ<1.25
     - 0.589
     - -0.0029
     - [-0.0087, +0.0000]
     - -0.009 / +0.000 / +0.000
   * - Ours (full, d-n alpha = 1)
     - median normal error°
     - 75.867
     - -0.0381
     - [-0.1143, +0.0000]
     - -0.114 / +0.000 / +0.000

(\*: the interval excludes 0)
