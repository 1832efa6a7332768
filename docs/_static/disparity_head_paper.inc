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
   * - paper weights and lr, sigmoid
     - 0
     - 0.580
     - 0.280
     - 89.4
     - +0.23
     - 98.4 %
     - 0.004
   * - paper weights and lr, exp
     - 0
     - 0.368
     - 0.443
     - 72.6
     - +0.76
     - 0.0 %
     - 0.418
   * - paper weights and lr, exp, normalized smoothness
     - 0
     - 0.367
     - 0.371
     - 76.4
     - +0.78
     - 0.0 %
     - 0.486
   * - paper weights and lr, exp, depth as predicted
     - 0
     - 0.518
     - 0.365
     - 81.2
     - +0.61
     - 0.0 %
     - 0.386
   * - paper weights and lr, exp, λn = 0.02
     - 0
     - 0.334
     - 0.482
     - 64.1
     - +0.84
     - 0.0 %
     - 0.379
   * - paper weights and lr, exp, λg = 0.01
     - 0
     - 0.368
     - 0.453
     - 72.1
     - +0.76
     - 0.0 %
     - 0.408
   * - paper weights, lr 1e-3, exp
     - 0
     - 0.348
     - 0.455
     - 75.0
     - +0.79
     - 0.0 %
     - 0.454
   * - paper weights + SSIM, lr 1e-3, exp
     - 0
     - 0.306
     - 0.516
     - 66.4
     - +0.86
     - 0.0 %
     - 0.479
   * - quick, sigmoid
     - 0
     - 0.199
     - 0.708
     - 44.2
     - +0.94
     - 2.3 %
     - 0.870
   * - quick, exp
     - 0
     - 0.188
     - 0.746
     - 44.3
     - +0.95
     - 0.0 %
     - 0.713
