.. list-table:: slow hand-held room video (0.11 px a frame), 900 + 300 steps
   :header-rows: 1

   * - variant
     - snippets (frames kept)
     - held-out Abs Rel
     - held-out δ<1.25
     - held-out normal median°
     - own video Abs Rel
     - own video normal median°
   * - constant depth
     -  
     - 0.2756
     - 0.5084
     - 14.65
     - 0.2019
     - 14.38
   * - every frame, stride 1
     - 118 (120 of 120 frames)
     - 0.2757
     - 0.5084
     - 14.65
     - 0.2019
     - 14.38
   * - static frames dropped
     - 35 (37 of 120 frames)
     - 0.2757
     - 0.5084
     - 14.65
     - 0.2019
     - 14.38
   * - strides 1, 2, 4
     - 346 (120 of 120 frames)
     - 0.2757
     - 0.5084
     - 14.65
     - 0.2019
     - 14.38
   * - frame stride 5
     - 110 (120 of 120 frames)
     - 0.2757
     - 0.5084
     - 14.65
     - 0.2019
     - 14.38
   * - dropped + strides 1, 2, 4
     - 97 (37 of 120 frames)
     - 0.2757
     - 0.5086
     - 15.00
     - 0.2020
     - 14.38
   * - stride 1 at 192x256
     - 118 (120 of 120 frames)
     - 0.4016
     - 0.3857
     - 80.44
     - 0.4302
     - 77.05
