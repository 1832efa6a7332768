.. list-table:: slow hand-held room video, strides 4, 8, 16, 900 + 300 steps: the video alone and with street sequences
   :header-rows: 1

   * - training seed
     - street sequences
     - held-out Abs Rel
     - held-out normal median°
     - held-out depth order ρ
     - own video Abs Rel
     - own video normal median°
     - own video depth order ρ
   * - constant depth
     -  
     - 0.2756
     - 14.65
     - +0.00
     - 0.2019
     - 14.38
     - +0.00
   * - 0
     - none
     - 0.2779
     - 52.67
     - +0.20
     - 0.2644
     - 13.40
     - -0.61
   * - 0
     - 24
     - **0.1575**
     - 48.90
     - +0.73
     - 0.2222
     - 36.06
     - +0.58
   * - 0
     - 48
     - 0.2391
     - 44.74
     - +0.56
     - 0.2249
     - 45.83
     - +0.62
   * - 1
     - none
     - 0.2767
     - 32.29
     - -0.37
     - 0.2059
     - 14.39
     - -0.45
   * - 1
     - 24
     - 0.2772
     - 63.19
     - +0.73
     - 0.4164
     - 70.14
     - +0.72
   * - 2
     - none
     - 0.3037
     - 39.00
     - -0.46
     - 0.3051
     - 14.45
     - -0.33
   * - 2
     - 24
     - **0.2297**
     - 49.15
     - +0.61
     - 0.2287
     - 44.04
     - +0.54
