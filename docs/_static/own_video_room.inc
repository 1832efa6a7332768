.. list-table::
   :header-rows: 1

   * - method
     - Abs Rel
     - Sq Rel
     - RMSE
     - δ<1.25
     - normal median°
     - depth order ρ
   * - constant (median-scaled)
     - 0.196
     - 0.213
     - 0.708
     - 0.710
     - 13.7
     - +0.00
   * - model
     - 0.198
     - 0.216
     - 0.714
     - 0.710
     - 13.9
     - -0.21
