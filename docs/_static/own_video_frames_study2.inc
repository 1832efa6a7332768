.. list-table:: slow hand-held room video (0.11 px a frame), 900 + 300 steps: wider strides and a street network to start from
   :header-rows: 1

   * - variant
     - held-out Abs Rel
     - held-out δ<1.25
     - held-out normal median°
     - held-out depth order ρ
     - own video Abs Rel
     - own video normal median°
     - own video depth order ρ
   * - constant depth
     - 0.2756
     - 0.5084
     - 14.65
     - +0.00
     - 0.2019
     - 14.38
     - +0.00
   * - strides 4, 8, 16
     - 0.2779
     - 0.6002
     - 52.67
     - +0.20
     - 0.2644
     - 13.40
     - -0.61
   * - strides 8, 16, 32
     - 0.3020
     - 0.4226
     - 71.68
     - +0.60
     - 0.5123
     - 47.79
     - -0.51
   * - street network, not trained on the video
     - 0.2500
     - 0.5566
     - 67.27
     - +0.68
     - 0.3050
     - 70.25
     - +0.53
   * - from the street network, strides 4, 8, 16
     - 0.2919
     - 0.4925
     - 27.66
     - +0.17
     - 0.2775
     - 14.43
     - +0.13
   * - from the street network, strides 4, 8, 16, lr 1e-4
     - 0.3989
     - 0.4577
     - 72.01
     - +0.50
     - 0.3415
     - 61.76
     - +0.10
   * - from the street network, strides 1, 2, 4
     - 0.2757
     - 0.5084
     - 14.65
     - -0.17
     - 0.2019
     - 14.38
     - -0.13
   * - from the street network, strides 1, 2, 4, lr 1e-4
     - 0.2820
     - 0.5034
     - 27.46
     - +0.02
     - 0.2074
     - 14.45
     - -0.09
   * - street network, not trained on the video (power study, seed 300)
     - 0.1778
     - 0.7106
     - 45.88
     - +0.75
     - 0.2977
     - 67.13
     - +0.66
   * - from the street network, strides 4, 8, 16, lr 1e-4 (power study, seed 300)
     - 0.5533
     - 0.3830
     - 46.28
     - -0.56
     - 0.6417
     - 19.98
     - -0.63
