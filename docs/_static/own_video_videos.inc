.. list-table:: five slow hand-held room videos, strides 4, 8, 16, 900 + 300 steps, training seed 0: the video alone and with street sequences
   :header-rows: 1

   * - video seed
     - training
     - own video Abs Rel
     - own video normal median°
     - own video depth order ρ
     - held-out Abs Rel
     - held-out normal median°
     - held-out depth order ρ
   * - 0
     - constant depth
     - 0.2019
     - 14.38
     - +0.00
     - 0.2756
     - 14.65
     - +0.00
   * -  
     - the video alone
     - 0.2644
     - 13.40
     - -0.61
     - 0.2779
     - 52.67
     - +0.20
   * -  
     - the video + 12 street sequences
     - 0.2158
     - 25.09
     - +0.24
     - **0.1948**
     - 57.76
     - +0.73
   * -  
     - the video + 24 street sequences
     - 0.2222
     - 36.06
     - +0.58
     - **0.1575**
     - 48.90
     - +0.73
   * - 1000
     - constant depth
     - 0.2742
     - 27.04
     - +0.00
     - 0.3014
     - 71.50
     - +0.00
   * -  
     - the video alone
     - 0.2743
     - 27.04
     - -0.16
     - 0.3014
     - 71.64
     - -0.25
   * -  
     - the video + 12 street sequences
     - **0.2150**
     - 54.66
     - +0.69
     - **0.2278**
     - 59.80
     - +0.76
   * -  
     - the video + 24 street sequences
     - 0.2763
     - 63.67
     - +0.76
     - 0.3159
     - 55.62
     - +0.80
   * - 2000
     - constant depth
     - 0.2988
     - 64.74
     - +0.00
     - 0.2370
     - 14.41
     - +0.00
   * -  
     - the video alone
     - 0.2988
     - 64.82
     - -0.01
     - 0.2370
     - 14.42
     - -0.23
   * -  
     - the video + 12 street sequences
     - **0.2182**
     - 44.46
     - +0.78
     - **0.1976**
     - 59.55
     - +0.60
   * -  
     - the video + 24 street sequences
     - **0.1924**
     - 39.87
     - +0.79
     - **0.2086**
     - 58.48
     - +0.54
   * - 3000
     - constant depth
     - 0.2465
     - 14.38
     - +0.00
     - 0.2777
     - 25.64
     - +0.00
   * -  
     - the video alone
     - 0.3640
     - 60.85
     - -0.25
     - 0.2886
     - 60.44
     - +0.10
   * -  
     - the video + 12 street sequences
     - 0.2967
     - 42.56
     - +0.01
     - 0.3015
     - 64.24
     - +0.66
   * -  
     - the video + 24 street sequences
     - 0.3207
     - 52.41
     - +0.21
     - 0.2988
     - 56.90
     - +0.57
   * - 4000
     - constant depth
     - 0.2846
     - 26.66
     - +0.00
     - 0.3660
     - 80.38
     - +0.00
   * -  
     - the video alone
     - 0.2923
     - 52.10
     - -0.06
     - 0.3750
     - 80.38
     - -0.20
   * -  
     - the video + 12 street sequences
     - **0.2748**
     - 58.17
     - +0.62
     - **0.3409**
     - 55.84
     - +0.56
   * -  
     - the video + 24 street sequences
     - 0.3082
     - 53.69
     - +0.37
     - 0.4121
     - 66.27
     - +0.02

