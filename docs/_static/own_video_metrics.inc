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
     - 0.840
     - 9.455
     - 14.127
     - 0.185
     - 90.0
     - +0.00
   * - model
     - 0.178
     - 1.420
     - 6.790
     - 0.733
     - 32.1
     - +0.96
