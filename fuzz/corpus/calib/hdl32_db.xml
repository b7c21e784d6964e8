<?xml version="1.0" encoding="UTF-8" standalone="yes" ?>
<!DOCTYPE boost_serialization>
<boost_serialization signature="serialization::archive" version="4">
<DB class_id="0" tracking_level="0" version="0">
<distLSB_>0.2</distLSB_>
<!-- comment -->
<enabled_ class_id="6"><count>32</count>
<item>1</item>
<item>1</item>
<item>1</item>
<item>1</item>
<item>1</item>
<item>1</item>
<item>1</item>
<item>1</item>
<item>1</item>
<item>1</item>
<item>1</item>
<item>1</item>
<item>1</item>
<item>1</item>
<item>1</item>
<item>1</item>
<item>1</item>
<item>1</item>
<item>1</item>
<item>1</item>
<item>1</item>
<item>1</item>
<item>1</item>
<item>1</item>
<item>1</item>
<item>1</item>
<item>1</item>
<item>1</item>
<item>1</item>
<item>1</item>
<item>1</item>
<item>1</item>
</enabled_>
<points_ class_id="8" tracking_level="0" version="0"><count>32</count><item_version>1</item_version>
<item><px><id_>0</id_><rotCorrection_>0.5</rotCorrection_><vertCorrection_>-30.67</vertCorrection_><distCorrection_>1.5</distCorrection_><vertOffsetCorrection_>0.2</vertOffsetCorrection_><horizOffsetCorrection_>-0.1</horizOffsetCorrection_></px></item>
<item><px><id_>1</id_><rotCorrection_>0.5</rotCorrection_><vertCorrection_>-9.3299999</vertCorrection_><distCorrection_>1.5</distCorrection_><vertOffsetCorrection_>0.2</vertOffsetCorrection_><horizOffsetCorrection_>-0.1</horizOffsetCorrection_></px></item>
<item><px><id_>2</id_><rotCorrection_>0.5</rotCorrection_><vertCorrection_>-29.330000000000002</vertCorrection_><distCorrection_>1.5</distCorrection_><vertOffsetCorrection_>0.2</vertOffsetCorrection_><horizOffsetCorrection_>-0.1</horizOffsetCorrection_></px></item>
<item><px><id_>3</id_><rotCorrection_>0.5</rotCorrection_><vertCorrection_>-8.0</vertCorrection_><distCorrection_>1.5</distCorrection_><vertOffsetCorrection_>0.2</vertOffsetCorrection_><horizOffsetCorrection_>-0.1</horizOffsetCorrection_></px></item>
<item><px><id_>4</id_><rotCorrection_>0.5</rotCorrection_><vertCorrection_>-28.0</vertCorrection_><distCorrection_>1.5</distCorrection_><vertOffsetCorrection_>0.2</vertOffsetCorrection_><horizOffsetCorrection_>-0.1</horizOffsetCorrection_></px></item>
<item><px><id_>5</id_><rotCorrection_>0.5</rotCorrection_><vertCorrection_>-6.6700001</vertCorrection_><distCorrection_>1.5</distCorrection_><vertOffsetCorrection_>0.2</vertOffsetCorrection_><horizOffsetCorrection_>-0.1</horizOffsetCorrection_></px></item>
<item><px><id_>6</id_><rotCorrection_>0.5</rotCorrection_><vertCorrection_>-26.67</vertCorrection_><distCorrection_>1.5</distCorrection_><vertOffsetCorrection_>0.2</vertOffsetCorrection_><horizOffsetCorrection_>-0.1</horizOffsetCorrection_></px></item>
<item><px><id_>7</id_><rotCorrection_>0.5</rotCorrection_><vertCorrection_>-5.3299999</vertCorrection_><distCorrection_>1.5</distCorrection_><vertOffsetCorrection_>0.2</vertOffsetCorrection_><horizOffsetCorrection_>-0.1</horizOffsetCorrection_></px></item>
<item><px><id_>8</id_><rotCorrection_>0.5</rotCorrection_><vertCorrection_>-25.33</vertCorrection_><distCorrection_>1.5</distCorrection_><vertOffsetCorrection_>0.2</vertOffsetCorrection_><horizOffsetCorrection_>-0.1</horizOffsetCorrection_></px></item>
<item><px><id_>9</id_><rotCorrection_>0.5</rotCorrection_><vertCorrection_>-4.0</vertCorrection_><distCorrection_>1.5</distCorrection_><vertOffsetCorrection_>0.2</vertOffsetCorrection_><horizOffsetCorrection_>-0.1</horizOffsetCorrection_></px></item>
<item><px><id_>10</id_><rotCorrection_>0.5</rotCorrection_><vertCorrection_>-24.000000000000004</vertCorrection_><distCorrection_>1.5</distCorrection_><vertOffsetCorrection_>0.2</vertOffsetCorrection_><horizOffsetCorrection_>-0.1</horizOffsetCorrection_></px></item>
<item><px><id_>11</id_><rotCorrection_>0.5</rotCorrection_><vertCorrection_>-2.6700001</vertCorrection_><distCorrection_>1.5</distCorrection_><vertOffsetCorrection_>0.2</vertOffsetCorrection_><horizOffsetCorrection_>-0.1</horizOffsetCorrection_></px></item>
<item><px><id_>12</id_><rotCorrection_>0.5</rotCorrection_><vertCorrection_>-22.67</vertCorrection_><distCorrection_>1.5</distCorrection_><vertOffsetCorrection_>0.2</vertOffsetCorrection_><horizOffsetCorrection_>-0.1</horizOffsetCorrection_></px></item>
<item><px><id_>13</id_><rotCorrection_>0.5</rotCorrection_><vertCorrection_>-1.33</vertCorrection_><distCorrection_>1.5</distCorrection_><vertOffsetCorrection_>0.2</vertOffsetCorrection_><horizOffsetCorrection_>-0.1</horizOffsetCorrection_></px></item>
<item><px><id_>14</id_><rotCorrection_>0.5</rotCorrection_><vertCorrection_>-21.33</vertCorrection_><distCorrection_>1.5</distCorrection_><vertOffsetCorrection_>0.2</vertOffsetCorrection_><horizOffsetCorrection_>-0.1</horizOffsetCorrection_></px></item>
<item><px><id_>15</id_><rotCorrection_>0.5</rotCorrection_><vertCorrection_>0.0</vertCorrection_><distCorrection_>1.5</distCorrection_><vertOffsetCorrection_>0.2</vertOffsetCorrection_><horizOffsetCorrection_>-0.1</horizOffsetCorrection_></px></item>
<item><px><id_>16</id_><rotCorrection_>0.5</rotCorrection_><vertCorrection_>-20.0</vertCorrection_><distCorrection_>1.5</distCorrection_><vertOffsetCorrection_>0.2</vertOffsetCorrection_><horizOffsetCorrection_>-0.1</horizOffsetCorrection_></px></item>
<item><px><id_>17</id_><rotCorrection_>0.5</rotCorrection_><vertCorrection_>1.33</vertCorrection_><distCorrection_>1.5</distCorrection_><vertOffsetCorrection_>0.2</vertOffsetCorrection_><horizOffsetCorrection_>-0.1</horizOffsetCorrection_></px></item>
<item><px><id_>18</id_><rotCorrection_>0.5</rotCorrection_><vertCorrection_>-18.67</vertCorrection_><distCorrection_>1.5</distCorrection_><vertOffsetCorrection_>0.2</vertOffsetCorrection_><horizOffsetCorrection_>-0.1</horizOffsetCorrection_></px></item>
<item><px><id_>19</id_><rotCorrection_>0.5</rotCorrection_><vertCorrection_>2.6700001</vertCorrection_><distCorrection_>1.5</distCorrection_><vertOffsetCorrection_>0.2</vertOffsetCorrection_><horizOffsetCorrection_>-0.1</horizOffsetCorrection_></px></item>
<item><px><id_>20</id_><rotCorrection_>0.5</rotCorrection_><vertCorrection_>-17.33</vertCorrection_><distCorrection_>1.5</distCorrection_><vertOffsetCorrection_>0.2</vertOffsetCorrection_><horizOffsetCorrection_>-0.1</horizOffsetCorrection_></px></item>
<item><px><id_>21</id_><rotCorrection_>0.5</rotCorrection_><vertCorrection_>4.0</vertCorrection_><distCorrection_>1.5</distCorrection_><vertOffsetCorrection_>0.2</vertOffsetCorrection_><horizOffsetCorrection_>-0.1</horizOffsetCorrection_></px></item>
<item><px><id_>22</id_><rotCorrection_>0.5</rotCorrection_><vertCorrection_>-16.0</vertCorrection_><distCorrection_>1.5</distCorrection_><vertOffsetCorrection_>0.2</vertOffsetCorrection_><horizOffsetCorrection_>-0.1</horizOffsetCorrection_></px></item>
<item><px><id_>23</id_><rotCorrection_>0.5</rotCorrection_><vertCorrection_>5.3299999</vertCorrection_><distCorrection_>1.5</distCorrection_><vertOffsetCorrection_>0.2</vertOffsetCorrection_><horizOffsetCorrection_>-0.1</horizOffsetCorrection_></px></item>
<item><px><id_>24</id_><rotCorrection_>0.5</rotCorrection_><vertCorrection_>-14.67</vertCorrection_><distCorrection_>1.5</distCorrection_><vertOffsetCorrection_>0.2</vertOffsetCorrection_><horizOffsetCorrection_>-0.1</horizOffsetCorrection_></px></item>
<item><px><id_>25</id_><rotCorrection_>0.5</rotCorrection_><vertCorrection_>6.6700001</vertCorrection_><distCorrection_>1.5</distCorrection_><vertOffsetCorrection_>0.2</vertOffsetCorrection_><horizOffsetCorrection_>-0.1</horizOffsetCorrection_></px></item>
<item><px><id_>26</id_><rotCorrection_>0.5</rotCorrection_><vertCorrection_>-13.330000000000002</vertCorrection_><distCorrection_>1.5</distCorrection_><vertOffsetCorrection_>0.2</vertOffsetCorrection_><horizOffsetCorrection_>-0.1</horizOffsetCorrection_></px></item>
<item><px><id_>27</id_><rotCorrection_>0.5</rotCorrection_><vertCorrection_>8.0</vertCorrection_><distCorrection_>1.5</distCorrection_><vertOffsetCorrection_>0.2</vertOffsetCorrection_><horizOffsetCorrection_>-0.1</horizOffsetCorrection_></px></item>
<item><px><id_>28</id_><rotCorrection_>0.5</rotCorrection_><vertCorrection_>-12.000000000000002</vertCorrection_><distCorrection_>1.5</distCorrection_><vertOffsetCorrection_>0.2</vertOffsetCorrection_><horizOffsetCorrection_>-0.1</horizOffsetCorrection_></px></item>
<item><px><id_>29</id_><rotCorrection_>0.5</rotCorrection_><vertCorrection_>9.3299999</vertCorrection_><distCorrection_>1.5</distCorrection_><vertOffsetCorrection_>0.2</vertOffsetCorrection_><horizOffsetCorrection_>-0.1</horizOffsetCorrection_></px></item>
<item><px><id_>30</id_><rotCorrection_>0.5</rotCorrection_><vertCorrection_>-10.67</vertCorrection_><distCorrection_>1.5</distCorrection_><vertOffsetCorrection_>0.2</vertOffsetCorrection_><horizOffsetCorrection_>-0.1</horizOffsetCorrection_></px></item>
<item><px><id_>31</id_><rotCorrection_>0.5</rotCorrection_><vertCorrection_>10.67</vertCorrection_><distCorrection_>1.5</distCorrection_><vertOffsetCorrection_>0.2</vertOffsetCorrection_><horizOffsetCorrection_>-0.1</horizOffsetCorrection_></px></item>
</points_>
</DB>
</boost_serialization>
