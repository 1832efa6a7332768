.. list-table:: 16 held-out street scenes, x86_64, 2 cores, torch 2.13.0+cpu, 1 threads, Python 3.11.7
   :header-rows: 1

   * - case
     - seed
     - Abs Rel
     - δ<1.25
     - normal median°
     - depth order ρ
     - saturated
     - spread
   * - constant depth
     -  
     - 0.580
     - 0.280
     - 89.4
     - +0.00
     -  
     -  
   * - quick, sigmoid
     - 0
     - 0.199
     - 0.708
     - 44.2
     - +0.94
     - 2.3 %
     - 0.870
   * - quick, sigmoid
     - 1
     - 0.271
     - 0.625
     - 46.8
     - +0.94
     - 14.3 %
     - 0.560
   * - quick, sigmoid
     - 2
     - 0.209
     - 0.696
     - 42.7
     - +0.94
     - 3.1 %
     - 0.948
   * - quick, sigmoid
     - 3
     - 0.261
     - 0.641
     - 44.4
     - +0.95
     - 16.4 %
     - 0.562
   * - quick, sigmoid
     - 4
     - 0.246
     - 0.664
     - 48.6
     - +0.95
     - 12.6 %
     - 0.542
   * - quick, exp
     - 0
     - 0.188
     - 0.746
     - 44.3
     - +0.95
     - 0.0 %
     - 0.713
   * - quick, exp
     - 1
     - 0.181
     - 0.737
     - 41.6
     - +0.95
     - 0.0 %
     - 0.965
   * - quick, exp
     - 2
     - 0.209
     - 0.714
     - 44.5
     - +0.93
     - 0.0 %
     - 0.912
   * - quick, exp
     - 3
     - 0.191
     - 0.733
     - 37.4
     - +0.94
     - 0.0 %
     - 0.753
   * - quick, exp
     - 4
     - 0.187
     - 0.718
     - 41.2
     - +0.94
     - 0.0 %
     - 0.712

.. list-table:: paired by seed (* the interval excludes 0)
   :header-rows: 1

   * - case
     - metric
     - exp - sigmoid
     - 95 % interval
     - per seed
   * - quick, exp
     - Abs Rel
     - -0.0463
     - [-0.0761, -0.0163] \*
     - -0.011 / -0.090 / -0.000 / -0.070 / -0.060
   * - quick, exp
     - δ<1.25
     - +0.0628
     - [+0.0334, +0.0931] \*
     - +0.038 / +0.112 / +0.019 / +0.092 / +0.054
   * - quick, exp
     - normal median°
     - -3.5339
     - [-6.8177, -0.2502] \*
     - +0.107 / -5.191 / +1.863 / -7.036 / -7.413
