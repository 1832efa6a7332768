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
   * - stage 1, λs = 0.5, sigmoid
     - 0
     - 0.580
     - 0.280
     - 89.3
     - +0.75
     - 98.4 %
     - 0.004
   * - stage 1, λs = 0.5, sigmoid
     - 1
     - 0.580
     - 0.280
     - 89.4
     - +0.23
     - 100.0 %
     - 0.001
   * - stage 1, λs = 0.5, exp
     - 0
     - 0.289
     - 0.552
     - 51.0
     - +0.89
     - 0.0 %
     - 0.504
   * - stage 1, λs = 0.5, exp
     - 1
     - 0.256
     - 0.555
     - 50.6
     - +0.90
     - 0.0 %
     - 0.498
   * - stage 1, quick, sigmoid
     - 0
     - 0.299
     - 0.572
     - 57.2
     - +0.92
     - 0.0 %
     - 0.722
   * - stage 1, quick, sigmoid
     - 1
     - 0.320
     - 0.549
     - 61.3
     - +0.93
     - 18.5 %
     - 0.391
   * - stage 1, quick, exp
     - 0
     - 0.257
     - 0.620
     - 53.6
     - +0.92
     - 0.0 %
     - 0.578
   * - stage 1, quick, exp
     - 1
     - 0.209
     - 0.683
     - 51.3
     - +0.93
     - 0.0 %
     - 0.668
